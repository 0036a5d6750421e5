// The continuum endpoints' bodies: the stateless model and the model fitted to a sweep.
#include "continuum_view.hpp"

#include "jamflow/sweep/pressure_source.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>
#include <sstream>

#include "jamflow/analysis/analysis.hpp"
#include "jamflow/http/request_error.hpp"
#include "jamflow/sweep/sweep_request.hpp"
#include "query_number.hpp"

namespace jamflow::http {

namespace {

using nlohmann::json;
namespace ja = jamflow::analysis;

constexpr double k_default_size_ratio = 1.4;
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

// One finished job, read for the fit.
struct Measured {
  std::int64_t job_id = 0;
  double phi0_requested = 0.0, phi0 = 0.0, H = 0.0, f = 0.0;
  double Q = 0.0, Q_err = 0.0, plate_pressure = 0.0;
  double production_time = std::nan("");  // NaN when the result does not say
  std::optional<double> Pi;
  std::string status;
  double u_wall = 0.0;  // mean u of the bins next to the plates
  double size_ratio = k_default_size_ratio;
  ja::ProfileColumns profile;
};

std::vector<double> column(const json& doc, const char* object, const char* key) {
  std::vector<double> out;
  if (!doc.contains(object) || !doc.at(object).is_object()) return out;
  const json& o = doc.at(object);
  if (!o.contains(key) || !o.at(key).is_array()) return out;
  for (const auto& v : o.at(key)) out.push_back(v.is_number() ? v.get<double>() : std::nan(""));
  return out;
}

double number_in(const json& doc, const char* key, double fallback) {
  return doc.is_object() && doc.contains(key) && doc.at(key).is_number() ? doc.at(key).get<double>() : fallback;
}

// u at the plates, z = +-H/2: the first two bins at each side extrapolated linearly to the
// plate, the two sides averaged, not below 0 (0 without a profile).
double wall_velocity_of(const ja::ProfileColumns& c, double H) {
  const std::size_t n = c.z.size();
  if (n < 4 || c.u.size() != n) return 0.0;
  auto extrapolate = [&](std::size_t a, std::size_t b, double plate) {
    const double dz = c.z[b] - c.z[a];
    return dz != 0.0 ? c.u[a] + (plate - c.z[a]) * (c.u[b] - c.u[a]) / dz : c.u[a];
  };
  const double u = 0.5 * (extrapolate(0, 1, -0.5 * H) + extrapolate(n - 1, n - 2, 0.5 * H));
  return std::isfinite(u) ? std::max(0.0, u) : 0.0;
}

std::vector<Measured> measured_of(const std::vector<store::JobInfo>& jobs) {
  std::vector<Measured> out;
  for (const auto& job : jobs) {
    if (job.state != store::JobState::done || job.result_json.empty()) continue;
    const json result = json::parse(job.result_json, nullptr, false);
    const json scene = json::parse(job.scene_json, nullptr, false);
    if (!result.is_object() || !scene.is_object()) continue;
    Measured m;
    m.job_id = job.id;
    m.phi0_requested = number_in(scene, "phi0", 0.0);
    m.phi0 = number_in(result, "phi0", m.phi0_requested);
    m.H = number_in(scene, "H", 0.0);
    m.f = number_in(scene, "f", 0.0);
    m.size_ratio = number_in(scene, "size_ratio", k_default_size_ratio);
    m.status =
        result.contains("status") && result.at("status").is_string() ? result.at("status").get<std::string>() : "";
    if (m.status == "unstable") continue;
    m.Q = number_in(result, "Q", std::nan(""));
    m.Q_err = number_in(result, "Q_err", 0.0);
    m.plate_pressure = number_in(result, "plate_pressure", std::nan(""));
    m.production_time = number_in(result, "production_time", std::nan(""));
    if (result.contains("relaxed") && result.at("relaxed").is_object()) {
      const double pi = number_in(result.at("relaxed"), "plate_pressure", std::nan(""));
      if (std::isfinite(pi) && pi > 0.0) m.Pi = pi;
    }
    m.profile.z = column(result, "velocity_profile", "z");
    m.profile.u = column(result, "velocity_profile", "u");
    m.profile.sigma_xz = column(result, "stress_profile", "sigma_xz");
    m.profile.sigma_zz = column(result, "stress_profile", "sigma_zz");
    m.u_wall = wall_velocity_of(m.profile, m.H);
    out.push_back(std::move(m));
  }
  return out;
}

struct SweepFitData {
  ja::ContinuumFitInput input;
  std::map<std::pair<double, double>, double> Pi;  // by (phi0 realised, H)
  std::string pressure_source;
  std::vector<std::int64_t> rheology_jobs;  // job of each rheology point
  std::vector<Measured> measured;
};

SweepFitData prepare(const std::vector<store::JobInfo>& jobs, const ContinuumQuery& query) {
  SweepFitData data;
  data.measured = measured_of(jobs);
  // Pi(phi0) per family: the FIRE-relaxed plate pressure at f = 0 (the quasi-static limit,
  // Eq:p0), averaged over the family's results; else the plate pressure of its f = 0 runs.
  std::map<std::pair<double, double>, std::pair<double, int>> relaxed, static_runs;
  for (const auto& m : data.measured) {
    const auto key = std::pair(m.phi0, m.H);
    if (m.Pi) {
      relaxed[key].first += *m.Pi;
      relaxed[key].second += 1;
    }
    if (m.f == 0.0 && std::isfinite(m.plate_pressure) && !sweep::ended_at_the_switch(m.f, m.production_time)) {
      static_runs[key].first += m.plate_pressure;
      static_runs[key].second += 1;
    }
  }
  for (const auto& [key, sum] : static_runs) data.Pi[key] = sum.first / sum.second;
  for (const auto& [key, sum] : relaxed) data.Pi[key] = sum.first / sum.second;
  data.pressure_source = relaxed.empty() ? (static_runs.empty() ? "none" : "plate_pressure at f = 0")
                                         : "relaxed.plate_pressure (FIRE, f = 0)";

  // B and phi_c: the sweep's pressure fit when it has one, the combined fit of /pressure (the
  // static pressure Pi per placement: pressure_source.hpp). They enter only through
  // phi0 > phi_c (each channel's Pi is measured), so without a fit phi_c is set below every phi0.
  ja::ContinuumParams fixed;
  std::vector<sweep::JobPoint> points;
  points.reserve(jobs.size());
  for (const auto& job : jobs) points.push_back(sweep::to_point(job));
  const auto pfit = ja::fit_pressure(
      sweep::pressure_data(sweep::select_pressure(points, sweep::PressureSource::static_relaxed).rows));
  double smallest_phi0 = 1.0;
  for (const auto& m : data.measured) smallest_phi0 = std::min(smallest_phi0, m.phi0);
  if (pfit.ok && pfit.phi_c < smallest_phi0) {
    fixed.B = pfit.B;
    fixed.phi_c = pfit.phi_c;
  } else {
    fixed.phi_c = std::max(1e-3, smallest_phi0 - 0.05);
    fixed.B = 1.0;
  }
  double ratio_sum = 0.0;
  int ratio_count = 0;
  for (const auto& m : data.measured) {
    ratio_sum += m.size_ratio;
    ++ratio_count;
  }
  const double s = ratio_count > 0 ? ratio_sum / ratio_count : k_default_size_ratio;
  fixed.d = 0.5 * (1.0 + s);
  data.input.fixed = fixed;

  for (const auto& m : data.measured) {
    if (m.f <= 0.0 || !std::isfinite(m.Q)) continue;
    const auto it = data.Pi.find({m.phi0, m.H});
    if (it == data.Pi.end()) continue;
    const double slip_flux = query.slip_measured ? fixed.rho_s * m.phi0 * m.H * m.u_wall : 0.0;
    if (query.use_flux) data.input.flux.push_back({m.phi0, m.H, m.f, m.Q - slip_flux, m.Q_err, it->second});
    if (query.use_rheology && m.status == "flowing" && !m.profile.z.empty()) {
      try {
        for (const auto& q : ja::local_rheology_points(m.profile, fixed.rho_s, fixed.d, query.rheology)) {
          data.input.rheology.push_back(q);
          data.rheology_jobs.push_back(m.job_id);
        }
      } catch (const std::invalid_argument&) {
        // A result whose columns differ in length contributes no points.
      }
    }
  }
  return data;
}

// u_wall at f, interpolated linearly between the measured forces (constant beyond them).
double wall_velocity(const std::vector<const Measured*>& sorted_by_f, double f) {
  if (sorted_by_f.empty()) return 0.0;
  if (f <= sorted_by_f.front()->f) return sorted_by_f.front()->u_wall;
  for (std::size_t i = 1; i < sorted_by_f.size(); ++i) {
    const auto* a = sorted_by_f[i - 1];
    const auto* b = sorted_by_f[i];
    if (f <= b->f && b->f > a->f) return a->u_wall + (f - a->f) / (b->f - a->f) * (b->u_wall - a->u_wall);
  }
  return sorted_by_f.back()->u_wall;
}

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

ContinuumQuery continuum_query(const httplib::Request& req) {
  ContinuumQuery query;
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

std::vector<store::JobInfo> group_jobs(store::JobStore& store, const sweep::SweepGroup& group) {
  std::vector<store::JobInfo> jobs;
  std::set<std::int64_t> seen;
  // Replicas of a converged search's bracket ends (fc_search.replicas) stay out: near-duplicate
  // runs one unit in the last place apart, which would move the measured f_c off the search's.
  const auto replicas = sweep::replica_forces(group);
  auto is_replica = [&](const store::JobInfo& job) {
    if (replicas.empty()) return false;
    const json scene = json::parse(job.scene_json, nullptr, false);
    if (!scene.is_object()) return false;
    return replicas.contains({number_in(scene, "phi0", 0.0), number_in(scene, "H", 0.0), number_in(scene, "f", 0.0)});
  };
  auto add = [&](std::int64_t sweep_id) {
    for (auto& job : store.sweep_jobs(sweep_id)) {
      if (is_replica(job)) continue;
      if (seen.insert(job.id).second) jobs.push_back(std::move(job));
    }
  };
  add(group.root.id);
  for (const auto& child : group.children) add(child.id);
  return jobs;
}

std::optional<FittedContinuum> fit_sweep_continuum(const std::vector<store::JobInfo>& jobs,
                                                   const ContinuumQuery& query) {
  const SweepFitData data = prepare(jobs, query);
  const auto fit = ja::fit_continuum(data.input);
  if (!fit.ok) return std::nullopt;
  return FittedContinuum{ja::fitted_params(data.input.fixed, fit), fit};
}

std::optional<double> fitted_fc_estimate(const FittedContinuum& model, double phi0, double H, double Pi) {
  if (!(phi0 > model.params.phi_c && phi0 < 1.0) || !(Pi > 0.0) || !(H > 0.0)) return std::nullopt;
  return ja::continuum_critical_force(model.params, {phi0, H, Pi});
}

json continuum_sweep_json(std::int64_t sweep_id, const std::vector<store::JobInfo>& jobs, const ContinuumQuery& query) {
  const SweepFitData data = prepare(jobs, query);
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
  std::map<std::pair<double, double>, std::vector<const Measured*>> by_channel;
  for (const auto& m : data.measured) {
    if (m.f > 0.0 && std::isfinite(m.Q)) by_channel[{m.phi0, m.H}].push_back(&m);
  }
  json series = json::array();
  double sum_sq = 0.0;
  int compared = 0;
  for (auto& [key, list] : by_channel) {
    std::sort(list.begin(), list.end(), [](const Measured* a, const Measured* b) { return a->f < b->f; });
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
      const double slip_flux = query.slip_measured ? p.rho_s * m->phi0 * m->H * m->u_wall : 0.0;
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
             {"Q", s.Q + (query.slip_measured ? p.rho_s * key.first * key.second * wall_velocity(list, f) : 0.0)}});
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
       {{"min_I", query.rheology.min_I},
        {"plate_bins", query.rheology.plate_bins},
        {"use_rheology", query.use_rheology},
        {"use_flux", query.use_flux},
        {"slip", query.slip_measured ? "measured" : "none"}}},
      {"fit", fit_body},
      {"Q_rms_rel_diff", compared > 0 ? json(std::sqrt(sum_sq / compared)) : json(nullptr)},
      {"Q_compared", compared},
      {"series", series},
      {"rheology", rheology}};
}

}  // namespace jamflow::http
