// Tables and plots of the continuum model's answers (POST /v1/continuum, GET .../continuum).
#include "continuum_output.hpp"

#include <algorithm>
#include <cmath>

#include "plots.hpp"
#include "table.hpp"

namespace jamflow::client {
namespace {

using nlohmann::json;

json at_or_null(const json& doc, const char* key) {
  return doc.is_object() && doc.contains(key) ? doc.at(key) : json(nullptr);
}

json relative(const json& value, const json& reference) {
  if (!value.is_number() || !reference.is_number() || reference.get<double>() == 0.0) return nullptr;
  return value.get<double>() / reference.get<double>() - 1.0;
}

}  // namespace

Report model_report(const json& answer, bool profile) {
  Report report;
  const json asym = at_or_null(answer, "asymptotic");
  for (const char* key : {"phi0", "H", "f", "f_c", "eps", "flowing", "Q", "U_M", "plug_half_width", "fluid_width",
                          "P_b", "mu_plate", "f_no_steady_flow"}) {
    report.notes.emplace_back(key, cell_text(at_or_null(answer, key)));
  }
  std::vector<Record> compare;
  for (const char* key : {"U_M", "Q", "fluid_width"}) {
    compare.push_back({{"quantity", key},
                       {"solver", at_or_null(answer, key)},
                       {"asymptotic", at_or_null(asym, key)},
                       {"rel_diff", relative(at_or_null(answer, key), at_or_null(asym, key))}});
  }
  Table table = records_table(compare, {"quantity", "solver", "asymptotic", "rel_diff"});
  table.title = "solver against the paper's leading order (Eq:le, Eq:umaxe, Eq:Qe; (mu_2 - mu_s))";
  report.tables.push_back(std::move(table));
  if (profile && answer.contains("z")) {
    std::vector<Record> rows;
    const auto& z = answer.at("z");
    for (std::size_t i = 0; i < z.size(); ++i) {
      Record r;
      for (const char* key : {"z", "u", "sigma", "mu", "phi", "shear_rate"}) {
        if (answer.contains(key) && answer.at(key).is_array() && i < answer.at(key).size())
          r.emplace_back(key, answer.at(key)[i]);
      }
      rows.push_back(std::move(r));
    }
    Table t = records_table(rows, {"z", "u", "sigma", "mu", "phi", "shear_rate"});
    t.title = "profile";
    report.tables.push_back(std::move(t));
  }
  return report;
}

Report continuum_report(const json& answer) {
  Report report;
  const json fit = at_or_null(answer, "fit");
  for (const char* key : {"ok", "converged", "reason", "mu_s", "mu_s_err", "mu_2", "mu_2_err", "I_0", "I_0_err",
                          "chi2_reduced", "rheology_points", "flux_points", "delta_mu", "iterations"}) {
    const json value = at_or_null(fit, key);
    const bool blank = value.is_null() || (value.is_string() && value.get_ref<const std::string&>().empty());
    if (std::string(key) == "reason" && blank) continue;
    report.notes.emplace_back(std::string("fit.") + key, cell_text(value));
  }
  const json fixed = at_or_null(answer, "fixed");
  report.notes.emplace_back("slip", cell_text(at_or_null(at_or_null(answer, "rheology_options"), "slip")));
  for (const char* key : {"rho_s", "d", "pressure_source"})
    report.notes.emplace_back(std::string("fixed.") + key, cell_text(at_or_null(fixed, key)));
  report.notes.emplace_back("Q_rms_rel_diff", cell_text(at_or_null(answer, "Q_rms_rel_diff")));
  std::vector<Record> channels, points;
  for (const auto& s : answer.value("series", json::array())) {
    const json measured = at_or_null(s, "f_c_measured");
    channels.push_back({{"phi0", at_or_null(s, "phi0")},
                        {"H", at_or_null(s, "H")},
                        {"Pi", at_or_null(s, "Pi")},
                        {"f_c_measured", at_or_null(measured, "f_c")},
                        {"f_low", at_or_null(measured, "f_low")},
                        {"f_c_predicted", at_or_null(s, "f_c_predicted")}});
    for (const auto& p : s.value("points", json::array())) {
      points.push_back({{"phi0", at_or_null(s, "phi0")},
                        {"H", at_or_null(s, "H")},
                        {"f", at_or_null(p, "f")},
                        {"Q", at_or_null(p, "Q")},
                        {"Q_err", at_or_null(p, "Q_err")},
                        {"Q_model", at_or_null(p, "Q_model")},
                        {"Q_rel_diff", at_or_null(p, "Q_rel_diff")},
                        {"u_wall", at_or_null(p, "u_wall")},
                        {"status", at_or_null(p, "status")}});
    }
  }
  Table t1 = records_table(channels, {"phi0", "H", "Pi", "f_c_measured", "f_low", "f_c_predicted"});
  t1.title = "f_c per (phi0, H): measured (Q > 1e-4 H^2) and predicted by the fitted model";
  Table t2 = records_table(points, {"phi0", "H", "f", "Q", "Q_err", "Q_model", "Q_rel_diff", "u_wall", "status"});
  t2.title = "Q(f): measured and predicted";
  report.tables.push_back(std::move(t1));
  report.tables.push_back(std::move(t2));
  return report;
}

Plot continuum_flux_plot(const json& answer) {
  Plot plot{"mass flux Q(f): measured (points) and the fitted continuum model (dashed)",
            "f  [k d0/m0]",
            "Q  [sqrt(m0 k)]",
            true,
            true,
            {}};
  for (const auto& s : answer.value("series", json::array())) {
    const std::string label = pair_label(s.value("phi0", 0.0), s.value("H", 0.0));
    Series measured{label, {}, true, false, false};
    for (const auto& p : s.value("points", json::array())) {
      if (p.at("f").is_number() && p.at("Q").is_number())
        measured.points.emplace_back(p.at("f").get<double>(), p.at("Q").get<double>());
    }
    std::sort(measured.points.begin(), measured.points.end());
    plot.series.push_back(std::move(measured));
    Series model{"model " + label, {}, false, true, true};
    for (const auto& c : s.value("curve", json::array())) {
      if (c.at("Q").get<double>() > 0.0) model.points.emplace_back(c.at("f").get<double>(), c.at("Q").get<double>());
    }
    if (!model.points.empty()) plot.series.push_back(std::move(model));
  }
  return plot;
}

Plot continuum_rheology_plot(const json& answer) {
  Plot plot{"local mu(I) from the profiles (points) and the fitted Eq:mcI (dashed)",
            "I",
            "mu = |sigma_xz|/sigma_zz",
            true,
            false,
            {}};
  Series measured{"local points", {}, true, false, false};
  Series model{"mu(I) fitted (the server's mu_model at each I)", {}, false, true, true};
  for (const auto& q : answer.value("rheology", json::array())) {
    const double I = q.value("I", 0.0), mu = q.value("mu", 0.0);
    measured.points.emplace_back(I, mu);
    if (q.contains("mu_model") && q.at("mu_model").is_number())
      model.points.emplace_back(I, q.at("mu_model").get<double>());
  }
  std::sort(model.points.begin(), model.points.end());
  plot.series.push_back(std::move(measured));
  if (!model.points.empty()) plot.series.push_back(std::move(model));
  return plot;
}

}  // namespace jamflow::client
