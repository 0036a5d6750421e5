// Building the paper's plots from server answers.
#include "plots.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include "report.hpp"
#include "table.hpp"

namespace jamflow::client {
namespace {

std::optional<double> field(const Record& record, std::initializer_list<const char*> names) {
  for (const char* name : names) {
    for (const auto& [key, value] : record) {
      const bool match = key == name || (key.size() > std::string(name).size() &&
                                         key.compare(key.size() - std::string(name).size() - 1, std::string::npos,
                                                     std::string(".") + name) == 0);
      if (match && value.is_number()) return value.get<double>();
    }
  }
  return std::nullopt;
}

// The largest array of objects anywhere in the answer, preferring the given paths.
std::vector<Record> records_of(const nlohmann::json& answer, const std::vector<std::string>& paths) {
  const Report report = make_report(answer, {}, paths);
  if (report.tables.empty()) return {};
  for (const auto& path : paths) {
    for (const auto& table : report.tables) {
      if (table.title == path) {
        // Re-flatten the chosen array to keep typed values.
        const nlohmann::json* node = &answer;
        std::string rest = path;
        while (node != nullptr && !rest.empty()) {
          const auto dot = rest.find('.');
          const std::string key = rest.substr(0, dot);
          node = node->is_object() && node->contains(key) ? &(*node)[key] : nullptr;
          rest = dot == std::string::npos ? "" : rest.substr(dot + 1);
        }
        if (node != nullptr) return flatten_records(*node);
      }
    }
  }
  if (answer.is_array()) return flatten_records(answer);
  // Fall back to the first array of objects found by a walk of the objects.
  std::vector<const nlohmann::json*> stack = {&answer};
  while (!stack.empty()) {
    const nlohmann::json* node = stack.back();
    stack.pop_back();
    if (!node->is_object()) continue;
    for (const auto& [key, value] : node->items()) {
      if (value.is_array() && !value.empty() && value.front().is_object()) return flatten_records(value);
      if (value.is_object()) stack.push_back(&value);
    }
  }
  return {};
}

// Groups points by a label in first-seen order.
struct Grouper {
  std::vector<Series> series;
  std::map<std::string, std::size_t> index;
  void add(const std::string& label, double x, double y) {
    auto it = index.find(label);
    if (it == index.end()) {
      it = index.emplace(label, series.size()).first;
      series.push_back(Series{label, {}, true, false, false});
    }
    series[it->second].points.emplace_back(x, y);
  }
  std::vector<Series> sorted(bool lines) {
    for (auto& s : series) {
      std::sort(s.points.begin(), s.points.end());
      s.line = lines;
    }
    return series;
  }
};

std::string h_label(double H) { return "H = " + format_number(H, 6); }

Series dashed_curve(const std::string& label, const std::vector<std::pair<double, double>>& points) {
  Series s;
  s.label = label;
  s.points = points;
  s.markers = false;
  s.line = true;
  s.dashed = true;
  return s;
}

// n points log-spaced over [lo, hi].
std::vector<double> log_space(double lo, double hi, int n) {
  std::vector<double> xs;
  if (!(lo > 0) || !(hi > lo)) return xs;
  for (int i = 0; i < n; ++i) xs.push_back(lo * std::pow(hi / lo, static_cast<double>(i) / (n - 1)));
  return xs;
}

std::pair<double, double> x_extent(const std::vector<Series>& series) {
  double lo = INFINITY;
  double hi = -INFINITY;
  for (const auto& s : series) {
    for (const auto& [x, y] : s.points) {
      if (x > 0 && y > 0) {
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
    }
  }
  return {lo, hi};
}

}  // namespace

std::string pair_label(double phi0, double H) {
  std::string label(1, '(');
  label += format_number(phi0, 6);
  label += ", ";
  label += format_number(H, 6);
  label += ')';
  return label;
}

std::optional<double> find_number(const nlohmann::json& doc, const std::string& key) {
  if (!doc.is_object()) return std::nullopt;
  if (doc.contains(key) && doc[key].is_number()) return doc[key].get<double>();
  for (const auto& [name, value] : doc.items()) {
    if (value.is_object()) {
      if (const auto found = find_number(value, key)) return found;
    }
  }
  return std::nullopt;
}

Plot flux_plot(const nlohmann::json& flux) {
  Plot plot{"mass flux Q against the force f", "f  [k d0/m0]", "Q  [sqrt(m0 k)]", true, true, {}};
  Grouper groups;
  for (const auto& record : records_of(flux, {"series", "curves", "groups"})) {
    const auto phi0 = field(record, {"phi0_requested", "phi0"});
    const auto H = field(record, {"H"});
    const auto f = field(record, {"f"});
    const auto Q = field(record, {"Q"});
    if (phi0 && H && f && Q) groups.add(pair_label(*phi0, *H), *f, *Q);
  }
  plot.series = groups.sorted(true);
  return plot;
}

Plot fc_plot(const nlohmann::json& fc) {
  Plot plot{"critical force f_c against φ0 (Q > 1e-4 H² rule)", "φ0", "f_c  [k d0/m0]", false, true, {}};
  Grouper groups;
  for (const auto& record : records_of(fc, {"series", "rows", "groups"})) {
    const auto phi0 = field(record, {"phi0"});
    const auto H = field(record, {"H"});
    const auto f_c = field(record, {"f_c", "fc"});
    if (phi0 && H && f_c) groups.add(h_label(*H), *phi0, *f_c);
  }
  plot.series = groups.sorted(true);
  return plot;
}

Plot pressure_plot(const nlohmann::json& pressure, std::optional<double> phi_c) {
  // Each H against its own fit's phi_c (channels jam at their own phi_c: the finite-size shift),
  // with its own fitted curve P = B x + C x^2 (x = phi0 - phi_c; C = 0 for the line model); a given
  // phi_c, or the combined fit (else the combined threshold rule) for an H without a fit, puts
  // every H on one axis.
  const bool given = phi_c.has_value();
  std::optional<double> combined_B, combined_C, combined_phi_c = phi_c;
  if (pressure.contains("combined") && pressure["combined"].is_object()) {
    const auto& combined = pressure["combined"];
    const auto fit = combined.value("fit", nlohmann::json::object());
    if (fit.is_object() && fit.value("ok", false)) {
      combined_B = find_number(fit, "B");
      combined_C = find_number(fit, "C");
      if (!combined_phi_c) combined_phi_c = find_number(fit, "phi_c");
    }
    if (!combined_phi_c) combined_phi_c = find_number(combined.value("threshold", nlohmann::json::object()), "phi_c");
  }
  Plot plot{"plate pressure P at f = 0 against φ0 − φc", "φ0 − φc", "P  [k/d0]", true, true, {}};
  if (given) {
    plot.title += " (φc = " + format_number(*phi_c, 5) + ")";
  } else {
    plot.title += " (φc of each H's fit)";
  }
  Grouper groups;
  struct FitCurve {
    std::string label;
    double B, C, phi_c;
  };
  std::vector<FitCurve> curves;
  const nlohmann::json series = pressure.value("series", nlohmann::json::array());
  for (const auto& s : series.is_array() ? series : nlohmann::json::array()) {
    if (!s.is_object()) continue;
    const auto H = find_number(s, "H");
    const std::string label = H ? h_label(*H) : "all H";
    std::optional<double> x0 = combined_phi_c, B = combined_B, C = combined_C;
    const auto fit = s.value("fit", nlohmann::json::object());
    if (!given && fit.is_object() && fit.value("ok", false)) {
      x0 = find_number(fit, "phi_c");
      B = find_number(fit, "B");
      C = find_number(fit, "C");
    }
    if (!x0) continue;
    for (const auto& p : s.value("points", nlohmann::json::array())) {
      const auto phi0 = find_number(p, "phi0");
      const auto P = find_number(p, "P");
      if (phi0 && P) groups.add(label, *phi0 - *x0, *P);
    }
    if (B && (!given || curves.empty()))
      curves.push_back({given ? std::string("all H") : label, *B, C.value_or(0.0), *x0});
  }
  plot.series = groups.sorted(false);
  const auto [lo, hi] = x_extent(plot.series);
  for (const auto& fit : curves) {
    std::vector<std::pair<double, double>> curve;
    for (const double x : log_space(lo, hi, 20)) curve.emplace_back(x, fit.B * x + fit.C * x * x);
    if (!curve.empty()) {
      plot.series.push_back(dashed_curve("P = B x + C x², " + fit.label + ": B = " + format_number(fit.B, 3) +
                                             ", C = " + format_number(fit.C, 3) +
                                             ", φc = " + format_number(fit.phi_c, 4),
                                         curve));
    }
  }
  return plot;
}

Plot flux_collapse_plot(const nlohmann::json& collapse) {
  Plot plot{"flux collapse (Eq. scaling)", "f H / (φ0 − φc)", "Q / (H² sqrt(φ0 − φc))", true, true, {}};
  if (const auto phi_c = find_number(collapse, "phi_c")) plot.title += ", φc = " + format_number(*phi_c, 5);
  const nlohmann::json* section = &collapse;
  for (const char* key : {"flux", "flux_scaling", "flux_collapse", "scaling"}) {
    if (collapse.is_object() && collapse.contains(key) && collapse[key].is_object()) {
      section = &collapse[key];
      break;
    }
  }
  Grouper groups;
  for (const auto& record : records_of(*section, {"rows", "points"})) {
    const auto phi0 = field(record, {"phi0_requested", "phi0"});
    const auto H = field(record, {"H"});
    const auto x = field(record, {"x"});
    const auto y = field(record, {"y"});
    if (phi0 && H && x && y) groups.add(pair_label(*phi0, *H), *x, *y);
  }
  plot.series = groups.sorted(false);
  const auto onset = section->value("onset_fit", nlohmann::json::object());
  const bool onset_ok = onset.is_object() && onset.value("ok", false);
  const auto alpha = onset_ok ? find_number(onset, "alpha") : std::nullopt;
  const auto beta = onset_ok ? find_number(onset, "beta") : std::nullopt;
  if (alpha && beta && *beta > 0) {
    const auto [lo, hi] = x_extent(plot.series);
    std::vector<std::pair<double, double>> curve;
    for (const double x : log_space(std::max(lo, 1.0 / *beta * 1.001), hi, 40)) {
      curve.emplace_back(x, *alpha * (*beta * x - 1) * (*beta * x - 1));
    }
    if (!curve.empty()) {
      plot.series.push_back(
          dashed_curve("α (β x − 1)², α = " + format_number(*alpha, 3) + ", β = " + format_number(*beta, 3), curve));
    }
  }
  return plot;
}

Plot fc_collapse_plot(const nlohmann::json& collapse) {
  Plot plot{"f_c collapse (Eq. scaling_fc)", "φ0 − φc", "f_c H  [k d0²/m0]", true, true, {}};
  if (const auto phi_c = find_number(collapse, "phi_c")) plot.title += ", φc = " + format_number(*phi_c, 5);
  const nlohmann::json* section = &collapse;
  for (const char* key : {"fc", "fc_scaling", "fc_collapse"}) {
    if (collapse.is_object() && collapse.contains(key) && collapse[key].is_object()) {
      section = &collapse[key];
      break;
    }
  }
  Grouper groups;
  for (const auto& record : records_of(*section, {"rows", "points"})) {
    const auto H = field(record, {"H"});
    const auto dphi = field(record, {"dphi", "phi0_minus_phi_c", "x"});
    const auto fcH = field(record, {"fcH", "fc_H", "f_c_H", "y"});
    if (H && dphi && fcH) groups.add(h_label(*H), *dphi, *fcH);
  }
  plot.series = groups.sorted(false);
  if (const auto slope = find_number(*section, "F_slope")) {
    const auto [lo, hi] = x_extent(plot.series);
    std::vector<std::pair<double, double>> line;
    for (const double x : log_space(lo, hi, 20)) line.emplace_back(x, *slope * x);
    if (!line.empty()) plot.series.push_back(dashed_curve("F(ξ) = " + format_number(*slope, 3) + " ξ", line));
  }
  return plot;
}

Plot profile_plot(const std::vector<nlohmann::json>& jobs) {
  Plot plot{"velocity profiles u(z)", "z  [d0]", "u  [d0 sqrt(k/m0)]", false, false, {}};
  for (const auto& job : jobs) {
    const nlohmann::json* result = job.contains("result") && job["result"].is_object() ? &job["result"] : &job;
    if (!result->contains("velocity_profile")) continue;
    const auto& profile = (*result)["velocity_profile"];
    if (!profile.contains("z") || !profile.contains("u") || !profile["z"].is_array() || !profile["u"].is_array()) {
      continue;
    }
    const nlohmann::json& scene = result->contains("scene") ? (*result)["scene"]
                                  : job.contains("scene")   ? job["scene"]
                                                            : nlohmann::json::object();
    const auto phi0 = find_number(scene, "phi0");
    const auto H = find_number(scene, "H");
    const auto f = find_number(scene, "f");
    Series s;
    s.label = (phi0 && H ? pair_label(*phi0, *H) : std::string("job")) + (f ? " f = " + format_number(*f, 3) : "");
    s.line = true;
    for (std::size_t i = 0; i < std::min(profile["z"].size(), profile["u"].size()); ++i) {
      if (profile["z"][i].is_number() && profile["u"][i].is_number()) {
        s.points.emplace_back(profile["z"][i].get<double>(), profile["u"][i].get<double>());
      }
    }
    plot.series.push_back(std::move(s));
  }
  return plot;
}

}  // namespace jamflow::client
