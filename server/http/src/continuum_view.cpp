// The continuum endpoints' bodies: the stateless model and the model fitted to a sweep.
#include "continuum_view.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "jamflow/analysis/analysis.hpp"
#include "jamflow/http/request_error.hpp"
#include "query_number.hpp"

namespace jamflow::http {

namespace {

using nlohmann::json;
namespace ja = jamflow::analysis;

// Profile nodes returned by POST /v1/continuum: every plug node and every 10th layer node.
constexpr std::size_t k_profile_stride = 10;
// Points of each predicted Q(f) curve between f_c and the largest measured force.
constexpr int k_curve_points = 40;

std::string text(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

double required_number(const json& doc, const char* key, double lo, double hi, bool lo_open, bool hi_open) {
  if (!doc.contains(key)) throw RequestError(400, key, std::string(key) + " is required");
  const json& v = doc.at(key);
  if (!v.is_number()) throw RequestError(400, key, std::string(key) + " must be a number");
  const double x = v.get<double>();
  const bool ok = std::isfinite(x) && (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  if (!ok) {
    throw RequestError(400, key,
                       std::string(key) + " must be in " + (lo_open ? "(" : "[") + text(lo) + ", " + text(hi) +
                           (hi_open ? ")" : "]") + ", got " + text(x));
  }
  return x;
}

// Every profile column of a solution, thinned symmetrically about z = 0.
json profile_json(const ja::ContinuumSolution& s) {
  json z = json::array(), u = json::array(), sigma = json::array(), mu = json::array(), phi = json::array(),
       rate = json::array();
  const std::size_t n = s.z.size();
  const std::size_t centre = n / 2;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t from_centre = i > centre ? i - centre : centre - i;
    if (s.shear_rate[i] > 0.0 && from_centre % k_profile_stride != 0 && i != 0 && i + 1 != n) continue;
    z.push_back(s.z[i]);
    u.push_back(s.u[i]);
    sigma.push_back(s.sigma[i]);
    mu.push_back(s.mu[i]);
    phi.push_back(s.phi[i]);
    rate.push_back(s.shear_rate[i]);
  }
  return {{"z", z}, {"u", u}, {"sigma", sigma}, {"mu", mu}, {"phi", phi}, {"shear_rate", rate}};
}

json params_json(const ja::ContinuumParams& p) {
  return {{"mu_s", p.mu_s},   {"mu_2", p.mu_2},   {"I_0", p.I_0}, {"B", p.B},
          {"phi_c", p.phi_c}, {"rho_s", p.rho_s}, {"d", p.d},     {"dilatancy", p.dilatancy}};
}

json number_or_null(double x) { return std::isfinite(x) ? json(x) : json(nullptr); }

}  // namespace

json continuum_model_json(const json& request) {
  if (!request.is_object()) throw RequestError(400, std::nullopt, "the body must be a JSON object");
  static const std::set<std::string> known{"mu_s", "mu_2", "I_0",   "B", "phi_c",    "phi0",
                                           "H",    "f",    "rho_s", "d", "dilatancy"};
  for (const auto& [key, value] : request.items()) {
    if (!known.count(key)) {
      throw RequestError(
          400, key, "unknown field '" + key + "'; allowed: mu_s, mu_2, I_0, B, phi_c, phi0, H, f, rho_s, d, dilatancy");
    }
  }
  ja::ContinuumParams p;
  p.mu_s = required_number(request, "mu_s", 0.0, 10.0, true, false);
  p.mu_2 = required_number(request, "mu_2", p.mu_s, 10.0, true, false);
  p.I_0 = required_number(request, "I_0", 0.0, 1000.0, true, false);
  p.B = required_number(request, "B", 0.0, 1e6, true, false);
  p.phi_c = required_number(request, "phi_c", 0.0, 1.0, true, true);
  const double phi0 = required_number(request, "phi0", p.phi_c, 1.0, true, true);
  const double H = required_number(request, "H", 0.0, 1e6, true, false);
  const double f = required_number(request, "f", 0.0, 10.0, false, false);
  if (request.contains("rho_s")) p.rho_s = required_number(request, "rho_s", 0.0, 1000.0, true, false);
  if (request.contains("d")) p.d = required_number(request, "d", 0.0, 1000.0, true, false);
  if (request.contains("dilatancy")) p.dilatancy = required_number(request, "dilatancy", 0.0, 10.0, false, false);
  const ja::ContinuumChannel channel{phi0, H, std::nullopt};
  const auto s = ja::solve_continuum(p, channel, f);
  if (!s.ok) throw RequestError(422, "f", s.reason);
  const auto a = ja::continuum_asymptotics(p, channel, f);
  json asym = {{"equations", "Eq:le, Eq:ue, Eq:umaxe, Eq:Qe with (mu_2 - mu_s); collapse alpha, beta after Eq:scaling"},
               {"f_c", a.f_c},
               {"alpha", a.alpha},
               {"beta", a.beta},
               {"plug_half_width", s.flowing ? json(0.5 * H - a.fluid_width) : json(0.5 * H)},
               {"fluid_width", a.fluid_width},
               {"U_M", a.U_M},
               {"Q", a.Q}};
  json body = {{"params", params_json(p)},
               {"phi0", phi0},
               {"H", H},
               {"f", f},
               {"f_c", s.f_c},
               {"eps", s.eps},
               {"flowing", s.flowing},
               {"Q", s.Q},
               {"U_M", s.U_M},
               {"plug_half_width", s.plug_half_width},
               {"fluid_width", s.fluid_width},
               {"P_b", s.P_b},
               {"phi_S", s.phi_S},
               {"mu_plate", s.mu_plate},
               {"f_no_steady_flow", p.dilatancy == 0.0 ? json(s.f_c * p.mu_2 / p.mu_s) : json(nullptr)},
               {"asymptotic", asym}};
  const json profile = profile_json(s);
  for (const auto& [key, value] : profile.items()) body[key] = value;
  return body;
}

sweep::ContinuumOptions continuum_query(const httplib::Request& req) {
  sweep::ContinuumOptions query;
  // The same parser as every other query number (decimal, given once); closed ranges here.
  query.rheology.min_I = query_number(req, "min_I", 0.0, 10.0, LowerEnd::closed).value_or(query.rheology.min_I);
  const double bins =
      query_number(req, "plate_bins", 0.0, 1000.0, LowerEnd::closed).value_or(query.rheology.plate_bins);
  if (bins != std::floor(bins)) {
    throw RequestError(400, "plate_bins",
                       "plate_bins must be an integer in [0, 1000], got '" + req.get_param_value("plate_bins") + "'");
  }
  query.rheology.plate_bins = static_cast<int>(bins);
  if (req.has_param("use")) {
    const std::string use = req.get_param_value("use");
    if (use != "all" && use != "flux" && use != "rheology") {
      throw RequestError(400, "use", "use must be one of all, flux, rheology; got '" + use + "'");
    }
    query.use_rheology = use != "flux";
    query.use_flux = use != "rheology";
  }
  if (req.has_param("slip")) {
    const std::string slip = req.get_param_value("slip");
    if (slip != "none" && slip != "measured") {
      throw RequestError(400, "slip", "slip must be none (Eq:BC, u = 0 at the plates) or measured; got '" + slip + "'");
    }
    query.slip_measured = slip == "measured";
  }
  return query;
}

json continuum_sweep_json(std::int64_t sweep_id, const std::vector<store::JobInfo>& jobs,
                          const sweep::ContinuumOptions& options) {
  const sweep::ContinuumInputs data = sweep::continuum_inputs(jobs, options);
  const auto fit = ja::fit_continuum(data.input);
  const ja::ContinuumParams p = ja::fitted_params(data.input.fixed, fit);
  const bool have_params = fit.ok || (fit.mu_s > 0.0 && fit.mu_2 > fit.mu_s && fit.I_0 > 0.0);

  json fit_body = {{"ok", fit.ok},
                   {"converged", fit.converged},
                   {"reason", fit.reason},
                   {"iterations", fit.iterations},
                   {"mu_s", have_params ? json(fit.mu_s) : json(nullptr)},
                   {"mu_s_err", fit.ok ? json(fit.mu_s_err) : json(nullptr)},
                   {"mu_2", have_params ? json(fit.mu_2) : json(nullptr)},
                   {"mu_2_err", fit.ok ? json(fit.mu_2_err) : json(nullptr)},
                   {"I_0", have_params ? json(fit.I_0) : json(nullptr)},
                   {"I_0_err", fit.ok ? json(fit.I_0_err) : json(nullptr)},
                   {"covariance", fit.ok ? json(fit.covariance) : json(nullptr)},
                   {"chi2", fit.chi2},
                   {"chi2_reduced", fit.chi2_reduced},
                   {"rheology_points", fit.rheology_points},
                   {"flux_points", fit.flux_points},
                   {"delta_mu", fit.delta_mu},
                   {"flux_rel_floor", data.input.flux_rel_floor},
                   {"flux_abs_floor", "1e-6 H^2"}};

  // Per (phi0, H): measured Q(f) with the prediction at each f, f_c measured and predicted, and a
  // predicted curve for plots.
  std::map<std::pair<double, double>, std::vector<const sweep::ContinuumRun*>> by_channel;
  for (const auto& m : data.runs) {
    if (m.f > 0.0 && std::isfinite(m.Q)) by_channel[{m.phi0, m.H}].push_back(&m);
  }
  json series = json::array();
  double sum_sq = 0.0;
  int compared = 0;
  for (auto& [key, list] : by_channel) {
    std::sort(list.begin(), list.end(),
              [](const sweep::ContinuumRun* a, const sweep::ContinuumRun* b) { return a->f < b->f; });
    const auto pi_it = data.Pi.find(key);
    std::optional<double> Pi;
    if (pi_it != data.Pi.end()) Pi = pi_it->second;
    std::vector<ja::FluxPoint> flux;
    for (const auto* m : list) flux.push_back({m->f, m->Q, m->Q_err});
    const auto measured_fc = ja::critical_force(key.second, flux);
    const ja::ContinuumChannel channel{key.first, key.second, Pi};
    json predicted_fc = nullptr;
    json rows = json::array();
    json curve = json::array();
    const bool can_predict = have_params && Pi && key.first > p.phi_c;
    if (can_predict) predicted_fc = ja::continuum_critical_force(p, channel);
    double f_top = 0.0;
    for (const auto* m : list) {
      json Q_model = nullptr, rel = nullptr;
      const double slip_flux = options.slip_measured ? p.rho_s * m->phi0 * m->H * m->u_wall : 0.0;
      if (can_predict) {
        const auto s = ja::solve_continuum(p, channel, m->f);
        if (s.ok) {
          const double predicted = s.Q + slip_flux;
          Q_model = predicted;
          if (m->status == "flowing" && m->Q > 0.0) {
            const double r = (predicted - m->Q) / m->Q;
            rel = r;
            sum_sq += r * r;
            ++compared;
          }
        }
      }
      f_top = std::max(f_top, m->f);
      rows.push_back({{"job_id", m->job_id},
                      {"f", m->f},
                      {"Q", m->Q},
                      {"Q_err", m->Q_err},
                      {"status", m->status},
                      {"plate_pressure", number_or_null(m->plate_pressure)},
                      {"u_wall", m->u_wall},
                      {"Q_slip", slip_flux},
                      {"Q_model", Q_model},
                      {"Q_rel_diff", rel}});
    }
    if (can_predict) {
      const double fc = predicted_fc.get<double>();
      const double f_end = std::max(f_top, fc) * 1.05;
      for (int k = 0; k <= k_curve_points; ++k) {
        const double f = fc * std::pow(f_end / fc, static_cast<double>(k) / k_curve_points);
        const auto s = ja::solve_continuum(p, channel, f, {200, false});
        if (!s.ok) break;
        curve.push_back(
            {{"f", f},
             {"Q", s.Q + (options.slip_measured ? p.rho_s * key.first * key.second * sweep::wall_velocity_at(list, f)
                                                : 0.0)}});
      }
    }
    series.push_back({{"phi0", key.first},
                      {"phi0_requested", list.front()->phi0_requested},
                      {"H", key.second},
                      {"Pi", Pi ? json(*Pi) : json(nullptr)},
                      {"f_c_measured",
                       {{"state", measured_fc.state},
                        {"f_c", measured_fc.crossing ? json(*measured_fc.crossing) : json(nullptr)},
                        {"f_low", measured_fc.below ? json(*measured_fc.below) : json(nullptr)}}},
                      {"f_c_predicted", predicted_fc},
                      {"points", rows},
                      {"curve", curve}});
  }

  json rheology = json::array();
  for (std::size_t i = 0; i < data.input.rheology.size(); ++i) {
    const auto& q = data.input.rheology[i];
    rheology.push_back({{"job_id", data.rheology_jobs[i]},
                        {"z", q.z},
                        {"shear_rate", q.shear_rate},
                        {"p", q.p},
                        {"I", q.I},
                        {"mu", q.mu},
                        {"mu_model", have_params ? json(ja::friction_of_inertial_number(p, q.I)) : json(nullptr)}});
  }
  const auto& fx = data.input.fixed;
  return {
      {"sweep_id", sweep_id},
      {"model",
       "section IV: Eq:x, Eq:z, Eq:mcI, Eq:BC, Def:Q with uniform phi = phi0 and p = Pi(phi0) measured per (phi0, H)"},
      {"fixed",
       {{"rho_s", fx.rho_s},
        {"d", fx.d},
        {"B", fx.B},
        {"phi_c", fx.phi_c},
        {"pressure_source", data.pressure_source},
        {"dilatancy", fx.dilatancy}}},
      {"rheology_options",
       {{"min_I", options.rheology.min_I},
        {"plate_bins", options.rheology.plate_bins},
        {"use_rheology", options.use_rheology},
        {"use_flux", options.use_flux},
        {"slip", options.slip_measured ? "measured" : "none"}}},
      {"fit", fit_body},
      {"Q_rms_rel_diff", compared > 0 ? json(std::sqrt(sum_sq / compared)) : json(nullptr)},
      {"Q_compared", compared},
      {"series", series},
      {"rheology", rheology}};
}

}  // namespace jamflow::http
