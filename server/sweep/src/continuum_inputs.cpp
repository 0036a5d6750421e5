// A sweep's jobs read as the continuum model's inputs (see continuum_inputs.hpp).
#include "jamflow/sweep/continuum_inputs.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "jamflow/analysis/analysis.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/sweep/pressure_source.hpp"
#include "jamflow/sweep/sweep_request.hpp"

namespace jamflow::sweep {

namespace {

using nlohmann::json;
namespace ja = jamflow::analysis;

std::vector<double> column(const json& doc, const char* object, const char* key) {
  std::vector<double> out;
  if (!doc.contains(object) || !doc.at(object).is_object()) return out;
  const json& o = doc.at(object);
  if (!o.contains(key) || !o.at(key).is_array()) return out;
  out.reserve(o.at(key).size());
  for (const auto& v : o.at(key)) out.push_back(v.is_number() ? v.get<double>() : std::nan(""));
  return out;
}

double number_in(const json& doc, const char* key, double fallback) {
  return doc.is_object() && doc.contains(key) && doc.at(key).is_number() ? doc.at(key).get<double>() : fallback;
}

}  // namespace

double wall_velocity_of(const ja::ProfileColumns& columns, double H) {
  const std::size_t n = columns.z.size();
  if (n < 4 || columns.u.size() != n) return 0.0;
  auto extrapolate = [&](std::size_t a, std::size_t b, double plate) {
    const double dz = columns.z[b] - columns.z[a];
    return dz != 0.0 ? columns.u[a] + (plate - columns.z[a]) * (columns.u[b] - columns.u[a]) / dz : columns.u[a];
  };
  const double u = 0.5 * (extrapolate(0, 1, -0.5 * H) + extrapolate(n - 1, n - 2, 0.5 * H));
  return std::isfinite(u) ? std::max(0.0, u) : 0.0;
}

std::vector<ContinuumRun> continuum_runs(const std::vector<store::JobInfo>& jobs) {
  const double default_size_ratio = Scene{}.size_ratio;
  std::vector<ContinuumRun> out;
  for (const auto& job : jobs) {
    if (job.state != store::JobState::done || job.result_json.empty()) continue;
    const json result = json::parse(job.result_json, nullptr, false);
    const json scene = json::parse(job.scene_json, nullptr, false);
    if (!result.is_object() || !scene.is_object()) continue;
    ContinuumRun m;
    m.job_id = job.id;
    m.phi0_requested = number_in(scene, "phi0", 0.0);
    m.phi0 = number_in(result, "phi0", m.phi0_requested);
    m.H = number_in(scene, "H", 0.0);
    m.f = number_in(scene, "f", 0.0);
    m.size_ratio = number_in(scene, "size_ratio", default_size_ratio);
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

double wall_velocity_at(const std::vector<const ContinuumRun*>& sorted_by_f, double f) {
  if (sorted_by_f.empty()) return 0.0;
  if (f <= sorted_by_f.front()->f) return sorted_by_f.front()->u_wall;
  for (std::size_t i = 1; i < sorted_by_f.size(); ++i) {
    const auto* a = sorted_by_f[i - 1];
    const auto* b = sorted_by_f[i];
    if (f <= b->f && b->f > a->f) return a->u_wall + (f - a->f) / (b->f - a->f) * (b->u_wall - a->u_wall);
  }
  return sorted_by_f.back()->u_wall;
}

ContinuumInputs continuum_inputs(const std::vector<store::JobInfo>& jobs, const ContinuumOptions& options) {
  ContinuumInputs data;
  data.runs = continuum_runs(jobs);
  std::map<std::pair<double, double>, std::pair<double, int>> relaxed, static_runs;
  for (const auto& m : data.runs) {
    const auto key = std::pair(m.phi0, m.H);
    if (m.Pi) {
      relaxed[key].first += *m.Pi;
      relaxed[key].second += 1;
    }
    if (m.f == 0.0 && std::isfinite(m.plate_pressure) && !ended_at_the_switch(m.f, m.production_time)) {
      static_runs[key].first += m.plate_pressure;
      static_runs[key].second += 1;
    }
  }
  for (const auto& [key, sum] : static_runs) data.Pi[key] = sum.first / sum.second;
  for (const auto& [key, sum] : relaxed) data.Pi[key] = sum.first / sum.second;
  data.pressure_source = relaxed.empty() ? (static_runs.empty() ? "none" : "plate_pressure at f = 0")
                                         : "relaxed.plate_pressure (FIRE, f = 0)";

  ja::ContinuumParams fixed;
  std::vector<JobPoint> points;
  points.reserve(jobs.size());
  for (const auto& job : jobs) points.push_back(to_point(job));
  const auto pfit = ja::fit_pressure(pressure_data(select_pressure(points, PressureSource::static_relaxed).rows));
  double smallest_phi0 = 1.0;
  for (const auto& m : data.runs) smallest_phi0 = std::min(smallest_phi0, m.phi0);
  if (pfit.ok && pfit.phi_c < smallest_phi0) {
    fixed.B = pfit.B;
    fixed.phi_c = pfit.phi_c;
  } else {
    fixed.phi_c = std::max(1e-3, smallest_phi0 - 0.05);
    fixed.B = 1.0;
  }
  double ratio_sum = 0.0;
  int ratio_count = 0;
  for (const auto& m : data.runs) {
    ratio_sum += m.size_ratio;
    ++ratio_count;
  }
  const double s = ratio_count > 0 ? ratio_sum / ratio_count : Scene{}.size_ratio;
  fixed.d = 0.5 * (1.0 + s);
  data.input.fixed = fixed;

  for (const auto& m : data.runs) {
    if (m.f <= 0.0 || !std::isfinite(m.Q)) continue;
    const auto it = data.Pi.find({m.phi0, m.H});
    if (it == data.Pi.end()) continue;
    const double slip_flux = options.slip_measured ? fixed.rho_s * m.phi0 * m.H * m.u_wall : 0.0;
    if (options.use_flux) data.input.flux.push_back({m.phi0, m.H, m.f, m.Q - slip_flux, m.Q_err, it->second});
    if (options.use_rheology && m.status == "flowing" && !m.profile.z.empty()) {
      try {
        for (const auto& q : ja::local_rheology_points(m.profile, fixed.rho_s, fixed.d, options.rheology)) {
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

std::vector<store::JobInfo> group_jobs(store::JobStore& store, const SweepGroup& group) {
  std::vector<store::JobInfo> jobs;
  std::set<std::int64_t> seen;
  const auto replicas = replica_forces(group);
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
                                                   const ContinuumOptions& options) {
  const ContinuumInputs data = continuum_inputs(jobs, options);
  const auto fit = ja::fit_continuum(data.input);
  if (!fit.ok) return std::nullopt;
  return FittedContinuum{ja::fitted_params(data.input.fixed, fit), fit};
}

std::optional<double> fitted_fc_estimate(const FittedContinuum& model, double phi0, double H, double Pi) {
  if (!(phi0 > model.params.phi_c && phi0 < 1.0) || !(Pi > 0.0) || !(H > 0.0)) return std::nullopt;
  return ja::continuum_critical_force(model.params, {phi0, H, Pi});
}

}  // namespace jamflow::sweep
