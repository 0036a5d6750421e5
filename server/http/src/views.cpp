// Response bodies: the sweep summaries, the paper's analysis tables, jobs and metrics.
#include "views.hpp"

#include "jamflow/search/f50_search.hpp"
#include "jamflow/search/search_driver.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "jamflow/analysis/analysis.hpp"
#include "jamflow/http/request_error.hpp"
#include "jamflow/sweep/sweep_request.hpp"

namespace jamflow::http {

namespace {

using nlohmann::json;
namespace ja = jamflow::analysis;

json opt(const std::optional<double>& value) { return value ? json(*value) : json(nullptr); }

json parse_or(const std::string& text, json fallback) {
  if (text.empty()) return fallback;
  auto doc = json::parse(text, nullptr, false);
  return doc.is_discarded() ? fallback : doc;
}

const char* k_quality_definition =
    "curves: one per H (f_c table) or per (phi0, H) with Q > 1e-4 H^2 (flux table); in (ln x, ln y) every point of "
    "curve i inside the ln x range of curve j != i is compared with j's piecewise-linear interpolation; "
    "rms_log_scatter is the root mean square of the differences in ln y";

json quality_json(const ja::CollapseQuality& q) {
  return {{"rms_log_scatter", opt(q.rms_log_scatter)},
          {"comparisons", q.comparisons},
          {"definition", k_quality_definition}};
}

// Finished forced points with a usable result, by (phi0, H).
std::map<std::pair<double, double>, std::vector<const sweep::JobPoint*>>
flux_series(const std::vector<sweep::JobPoint>& points, bool include_unstable) {
  std::map<std::pair<double, double>, std::vector<const sweep::JobPoint*>> out;
  for (const auto& p : points) {
    if (p.f <= 0.0 || !p.has_result) continue;
    if (!include_unstable && !p.answered()) continue;
    out[{p.phi0, p.H}].push_back(&p);
  }
  for (auto& [key, series] : out) {
    std::sort(series.begin(), series.end(), [](const sweep::JobPoint* a, const sweep::JobPoint* b) {
      return std::pair(a->f, a->seed) < std::pair(b->f, b->seed);
    });
  }
  return out;
}

// The points that answer at their force: no replica, nothing superseded (a classified run where
// a full-rule one ran, an unsettled run its extension ran on; sweep::superseded_points), as the f_c
// search reads them.
std::vector<const sweep::JobPoint*> answering(const std::vector<const sweep::JobPoint*>& series) {
  const auto superseded = sweep::superseded_points(series);
  std::vector<const sweep::JobPoint*> out;
  for (const auto* p : series) {
    if (!p->replica && !superseded.contains(p)) out.push_back(p);
  }
  return out;
}

// The points the f_c rule reads: a jammed run counts with Q = 0 (its window mean may still
// hold the decay before the arrest); a replica of a converged search's bracket end
// (fc_search.replicas) does not count: it is a statement about the bracket, not a point of it.
std::vector<ja::FluxPoint> to_flux(const std::vector<const sweep::JobPoint*>& series) {
  std::vector<ja::FluxPoint> out;
  for (const auto* p : answering(series)) out.push_back({p->f, p->threshold_Q(), p->Q_err});
  return out;
}

json fit_json(const ja::PressureFit& fit) {
  const auto when_ok = [&](double value) { return fit.ok ? json(value) : json(nullptr); };
  return {{"ok", fit.ok},
          {"reason", fit.reason},
          {"model", fit.model.empty() ? json(nullptr) : json(fit.model)},
          {"model_reason", fit.model_reason},
          {"B", when_ok(fit.B)},
          {"B_err", when_ok(fit.B_err)},
          {"B_interval95", fit.ok ? json({{"low", fit.B_low}, {"high", fit.B_high}}) : json(nullptr)},
          {"C", when_ok(fit.C)},
          {"C_err", when_ok(fit.C_err)},
          {"phi_c", when_ok(fit.phi_c)},
          {"phi_c_err", when_ok(fit.phi_c_err)},
          {"phi_c_interval95",
           fit.ok ? json({{"low", fit.phi_c_low}, {"high", fit.phi_c_high}, {"bounded", fit.phi_c_interval_bounded}})
                  : json(nullptr)},
          {"residual_rms", when_ok(fit.residual_rms)},
          {"points_used", fit.points_used},
          {"levels_used", fit.levels_used},
          {"dof", fit.ok ? json(fit.dof) : json(nullptr)},
          {"range", fit.ok ? json({{"min", fit.range_min}, {"max", fit.range_max}}) : json(nullptr)}};
}

json threshold_json(const ja::Crossing& c) {
  return {{"state", c.state}, {"phi_c", opt(c.crossing)}, {"phi0_below", opt(c.below)}, {"phi0_above", opt(c.above)}};
}

ja::PressureFit combined_fit(const sweep::PressureSelection& selection, std::optional<double> fit_min,
                             std::optional<double> fit_max) {
  return ja::fit_pressure(sweep::pressure_data(selection.rows), {fit_min, fit_max});
}

// Each H's pressure fit (all its points), by H.
std::map<double, ja::PressureFit> per_H_fits(const sweep::PressureSelection& selection, std::optional<double> fit_min,
                                             std::optional<double> fit_max) {
  std::map<double, std::vector<sweep::PressureRow>> by_H;
  for (const auto& row : selection.rows) by_H[row.job->H].push_back(row);
  std::map<double, ja::PressureFit> out;
  for (const auto& [H, rows] : by_H) out[H] = ja::fit_pressure(sweep::pressure_data(rows), {fit_min, fit_max});
  return out;
}

// {"<H>": phi_c} of the per-H fits; null when the collapse uses one phi_c.
json per_H_json(const std::map<double, double>& phi_c_per_H, bool requested) {
  if (!requested) return nullptr;
  json out = json::array();
  for (const auto& [H, phi_c] : phi_c_per_H) out.push_back({{"H", H}, {"phi_c", phi_c}});
  return out;
}

}  // namespace

json sweep_json(const sweep::SweepGroup& group, double now, std::int64_t computed_steps) {
  store::StateCounts counts = group.root.counts;
  const std::int64_t steps_done = computed_steps;
  double rate = group.root.particle_steps_per_s;
  json children = json::array();
  for (const auto& child : group.children) {
    counts.queued += child.counts.queued;
    counts.running += child.counts.running;
    counts.done += child.counts.done;
    counts.failed += child.counts.failed;
    counts.cancelled += child.counts.cancelled;
    rate += child.particle_steps_per_s;
    children.push_back(child.id);
  }
  const std::int64_t total = counts.total();
  const std::int64_t finished = counts.done + counts.failed + counts.cancelled;
  json remaining = nullptr, eta = nullptr;
  if (counts.done > 0) {
    const double mean = static_cast<double>(steps_done) / static_cast<double>(counts.done);
    const double left = mean * static_cast<double>(counts.queued + counts.running);
    remaining = left;
    const double elapsed = now - group.root.created_at;
    if (elapsed > 0.0 && steps_done > 0) eta = left / (static_cast<double>(steps_done) / elapsed);
  }
  return {{"id", group.root.id},
          {"name", group.root.name},
          {"kind", group.fc_search() ? "fc_search" : "grid"},
          {"parent", group.parent ? json(*group.parent) : json(nullptr)},
          {"priority", group.root.priority},
          {"created_at", group.root.created_at},
          {"cancelled_at", opt(group.root.cancelled_at)},
          {"request", group.request.is_discarded() ? json::object() : group.request},
          {"counts",
           {{"queued", counts.queued},
            {"running", counts.running},
            {"done", counts.done},
            {"failed", counts.failed},
            {"cancelled", counts.cancelled},
            {"total", total}}},
          {"progress", total > 0 ? static_cast<double>(finished) / static_cast<double>(total) : 1.0},
          {"particle_steps_done", steps_done},
          {"particle_steps_per_s", rate},
          {"particle_steps_remaining_estimate", remaining},
          {"eta_s", eta},
          {"children", children}};
}

json flux_json(std::int64_t sweep_id, const std::vector<sweep::JobPoint>& points) {
  json series = json::array();
  for (const auto& [key, list] : flux_series(points, true)) {
    json rows = json::array();
    for (const auto* p : list) {
      rows.push_back({{"f", p->f},
                      {"Q", p->Q},
                      {"Q_err", p->Q_err},
                      {"status", p->status},
                      {"stop_reason", p->stop_reason},
                      {"seed", p->seed},
                      {"job_id", p->id}});
    }
    series.push_back(
        {{"phi0", key.first}, {"H", key.second}, {"Q_threshold", ja::flux_threshold(key.second)}, {"points", rows}});
  }
  return {{"sweep_id", sweep_id}, {"series", series}};
}

json fc_json(std::int64_t sweep_id, const std::vector<sweep::JobPoint>& points, json search) {
  json series = json::array();
  for (const auto& [key, list] : flux_series(points, false)) {
    const auto c = ja::critical_force(key.second, to_flux(list));
    const auto f50 = search::grid_f50(key.second, answering(list));
    // A bracket end resting on a run that hit max_time while Q still drifted is not settled.
    series.push_back({{"phi0", key.first},
                      {"H", key.second},
                      {"Q_threshold", c.threshold},
                      {"state", c.state},
                      {"f_c", opt(c.crossing)},
                      {"f_low", opt(c.below)},
                      {"f_high", opt(c.above)},
                      {"unsettled", sweep::unsettled_bracket_ends(answering(list), c.below, c.above)},
                      {"points", list.size()},
                      {"f50", search::f50_estimate_json(f50)},
                      {"critical_force", search::series_critical_force_json(search::series_critical_force(c, f50))}});
  }
  return {{"sweep_id", sweep_id},
          {"rule", "f_c is the smallest f at which Q > Q_th = 1e-4 (H/d0)^2 Q0; f_low is the largest f below f_c "
                   "with Q <= Q_th and f_high = f_c; unstable points are left out; unsettled lists the bracket ends "
                   "that rest on a run stopped by max_time while Q still drifted; f50 is the same series under the "
                   "estimator of an f50 search (the search's rule), its prior a factor 3 beyond the forces run; "
                   "critical_force is the f_c that /collapse reads"},
          {"rule_critical_force", search::k_series_fc_rule},
          {"series", series},
          {"search", std::move(search)}};
}

json pressure_json(std::int64_t sweep_id, const std::vector<sweep::JobPoint>& points, sweep::PressureSource source,
                   std::optional<double> fit_min, std::optional<double> fit_max) {
  const sweep::PressureSelection selection = sweep::select_pressure(points, source);
  std::map<double, std::vector<sweep::PressureRow>> by_H;
  for (const auto& row : selection.rows) by_H[row.job->H].push_back(row);
  json series = json::array();
  std::vector<ja::ChannelPhiC> channels;
  for (const auto& [H, list] : by_H) {
    json rows = json::array();
    for (const auto& row : list) {
      const sweep::JobPoint* a = row.arrested;
      rows.push_back({{"phi0", row.job->phi0_realised},
                      {"phi0_requested", row.job->phi0},
                      {"P", row.P},
                      {"P_err", row.P_err},
                      {"seed", row.job->seed},
                      {"job_id", row.job->id},
                      {"stop_rule", row.job->stop_rule},
                      {"P_arrested", a ? json(a->P) : json(nullptr)},
                      {"P_arrested_err", a ? json(a->P_err) : json(nullptr)},
                      {"arrested_job_id", a ? json(a->id) : json(nullptr)}});
    }
    const auto data = sweep::pressure_data(list);
    const auto fit = ja::fit_pressure(data, {fit_min, fit_max});
    if (fit.ok) channels.push_back({H, fit.phi_c, fit.phi_c_err});
    series.push_back(
        {{"H", H}, {"points", rows}, {"fit", fit_json(fit)}, {"threshold", threshold_json(ja::threshold_phi_c(data))}});
  }
  json moving = json::array();
  for (const auto* p : selection.moving) {
    const double Q_th = ja::flux_threshold(p->H);
    std::ostringstream reason;
    reason << "still moving at its end (status " << p->status << ", stop_reason " << p->stop_reason << ", Q = " << p->Q
           << " against Q_th = " << Q_th << "): its plate pressure is that of a flow, left out of every fit";
    moving.push_back({{"job_id", p->id},
                      {"phi0", p->phi0_realised},
                      {"phi0_requested", p->phi0},
                      {"H", p->H},
                      {"seed", p->seed},
                      {"status", p->status},
                      {"stop_reason", p->stop_reason},
                      {"Q", p->Q},
                      {"Q_threshold", Q_th},
                      {"P", p->P},
                      {"reason", reason.str()}});
  }
  const auto all = sweep::pressure_data(selection.rows);
  const auto finite = ja::fit_finite_size(channels);
  json used = json::array();
  for (const auto& c : channels) used.push_back({{"H", c.H}, {"phi_c", c.phi_c}, {"phi_c_err", c.phi_c_err}});
  json finite_size = {{"ok", finite.ok},
                      {"reason", finite.reason},
                      {"rule", "weighted least squares of phi_c(H) = phi_c_inf - c/H over the H whose fit is ok, "
                               "weights 1/phi_c_err^2, covariance scaled by max(1, chi2/dof); interval95 = "
                               "phi_c_inf -+ 1.96 phi_c_inf_err"},
                      {"channels", used},
                      {"phi_c_inf", finite.ok ? json(finite.phi_c_inf) : json(nullptr)},
                      {"phi_c_inf_err", finite.ok ? json(finite.phi_c_inf_err) : json(nullptr)},
                      {"interval95", finite.ok
                                         ? json({{"low", finite.interval95_low}, {"high", finite.interval95_high}})
                                         : json(nullptr)},
                      {"c", finite.ok ? json(finite.c) : json(nullptr)},
                      {"c_err", finite.ok ? json(finite.c_err) : json(nullptr)},
                      {"chi2", finite.ok ? json(finite.chi2) : json(nullptr)},
                      {"dof", finite.dof},
                      {"scale", finite.ok ? json(finite.scale) : json(nullptr)}};
  return {{"sweep_id", sweep_id},
          {"source", sweep::pressure_source_name(source)},
          {"rule_source", source == sweep::PressureSource::static_relaxed
                              ? "P is the static pressure Pi of each (phi0, H, seed) placement, FIRE-relaxed at f = 0 "
                                "(relaxed.plate_pressure; a stop.rule static job of the family when there is one); "
                                "P_arrested is the plate pressure of the family's dynamic f = 0 run where it arrested"
                              : "P is the plate pressure of the dynamic f = 0 runs that arrested (the jammed rule "
                                "fired); runs still moving at their end are listed in moving and left out"},
          {"P_threshold", ja::k_pressure_threshold},
          {"rule_fit", ja::k_pressure_fit_rule},
          {"rule_threshold", "phi_c is the smallest phi0 with P > P_th = 1e-5"},
          {"series", series},
          {"moving", moving},
          {"finite_size", finite_size},
          {"combined",
           {{"fit", fit_json(ja::fit_pressure(all, {fit_min, fit_max}))},
            {"threshold", threshold_json(ja::threshold_phi_c(all))}}}};
}

json collapse_json(std::int64_t sweep_id, const std::vector<sweep::JobPoint>& points, const PhiCSource& phi_c_source,
                   double eps_max) {
  const std::vector<sweep::JobPoint>& pressure = phi_c_source.pressure_points ? *phi_c_source.pressure_points : points;
  const sweep::PressureSelection selection = sweep::select_pressure(pressure, phi_c_source.source);
  const auto fit = combined_fit(selection, std::nullopt, std::nullopt);
  std::optional<double> B;
  if (fit.ok) B = fit.B;
  double phi_c = 0.0;
  std::string source;
  if (phi_c_source.query) {
    phi_c = *phi_c_source.query;
    source = "query";
  } else if (fit.ok) {
    phi_c = fit.phi_c;
    source = "pressure_fit";
  } else {
    throw RequestError(409, phi_c_source.pressure_sweep ? "pressure_sweep" : "phi_c",
                       "phi_c is unknown: pass ?phi_c= or give the sweep (or ?pressure_sweep=) f = 0 points with "
                       "P > 1e-5 at 2 or more phi0 values (pressure fit: " +
                           fit.reason + ")");
  }
  std::map<double, double> phi_c_per_H;
  if (phi_c_source.per_H) {
    for (const auto& [H, per_H_fit] : per_H_fits(selection, std::nullopt, std::nullopt)) {
      if (per_H_fit.ok) phi_c_per_H[H] = per_H_fit.phi_c;
    }
  }
  const ja::CriticalFraction critical(phi_c, phi_c_per_H);

  std::vector<ja::FcInput> fc_inputs;
  std::vector<ja::FluxSeriesInput> flux_inputs;
  // Pi(phi0) of a family: the relaxed plate pressure any of its results recorded.
  std::map<std::pair<double, double>, double> Pi;
  for (const auto& p : points) {
    if (p.Pi) Pi[{p.phi0, p.H}] = *p.Pi;
  }
  // The tables use the realised phi0 of each series (equal for all its jobs: N depends on phi0,
  // L, H and size_ratio only) and name the requested one too.
  std::map<std::pair<double, double>, double> requested;
  std::map<std::pair<double, double>, search::SeriesCriticalForce> critical_of;
  for (const auto& [key, list] : flux_series(points, false)) {
    const auto critical = search::series_critical_force(ja::critical_force(key.second, to_flux(list)),
                                                        search::grid_f50(key.second, answering(list)));
    const double phi0 = list.front()->phi0_realised;
    requested[{phi0, key.second}] = key.first;
    critical_of[{phi0, key.second}] = critical;
    const std::optional<double> f_c = critical.f_c;
    if (f_c) {
      std::optional<double> pi;
      if (auto it = Pi.find(key); it != Pi.end()) pi = it->second;
      fc_inputs.push_back({phi0, key.second, *f_c, pi});
    }
    // Classified runs (stop_reason classified) tell a side of Q_th, not a Q: they bracket f_c
    // but stay out of the flux collapse and its onset fit.
    std::vector<ja::FluxPoint> measured;
    for (const auto* p : list) {
      if (!p->classified()) measured.push_back({p->f, p->Q, p->Q_err});
    }
    if (!measured.empty()) flux_inputs.push_back({phi0, key.second, measured, f_c});
  }
  auto requested_of = [&](double phi0, double H) {
    auto it = requested.find({phi0, H});
    return it == requested.end() ? phi0 : it->second;
  };
  const auto fc = ja::fc_collapse(fc_inputs, critical, B);
  const auto fl = ja::flux_collapse(flux_inputs, critical, eps_max);

  json fc_rows = json::array();
  for (const auto& r : fc.rows) {
    const search::SeriesCriticalForce& critical = critical_of.at({r.phi0, r.H});
    fc_rows.push_back({{"phi0", r.phi0},
                       {"phi0_requested", requested_of(r.phi0, r.H)},
                       {"H", r.H},
                       {"f_c", opt(critical.f_c)},
                       {"f_c_rule", critical.rule},
                       {"f_c_ci_low", opt(critical.ci_low)},
                       {"f_c_ci_high", opt(critical.ci_high)},
                       {"phi0_minus_phi_c", r.dphi},
                       {"fc_H", r.fcH},
                       {"mu_s", opt(r.mu_s)}});
  }
  json flux_rows = json::array();
  for (const auto& r : fl.rows) {
    flux_rows.push_back({{"phi0", r.phi0},
                         {"phi0_requested", requested_of(r.phi0, r.H)},
                         {"H", r.H},
                         {"f", r.f},
                         {"Q", r.Q},
                         {"x", r.x},
                         {"y", r.y}});
  }
  const auto& on = fl.onset;
  json onset = {{"ok", on.ok},
                {"reason", on.reason},
                {"alpha", on.ok ? json(on.alpha) : json(nullptr)},
                {"alpha_err", on.ok ? json(on.alpha_err) : json(nullptr)},
                {"beta", on.ok ? json(on.beta) : json(nullptr)},
                {"beta_err", on.ok ? json(on.beta_err) : json(nullptr)},
                {"points_used", on.points_used},
                {"eps_max", on.eps_max}};
  return {
      {"sweep_id", sweep_id},
      {"phi_c", phi_c},
      {"phi_c_source", source},
      {"phi_c_per_H", per_H_json(phi_c_per_H, phi_c_source.per_H)},
      {"pressure_sweep", phi_c_source.pressure_sweep ? json(*phi_c_source.pressure_sweep) : json(nullptr)},
      {"pressure_source", sweep::pressure_source_name(phi_c_source.source)},
      {"B", opt(B)},
      {"rho_s", ja::k_rho_s},
      {"fc_scaling",
       {{"equation", "Eq:scaling_fc"},
        {"rule_f_c", search::k_series_fc_rule},
        {"rows", fc_rows},
        {"F_slope", opt(fc.slope)},
        {"F_slope_err", opt(fc.slope_err)},
        {"F_slope_rms_log", opt(fc.slope_rms_log)},
        {"F_slope_points", fc.slope_points},
        {"quality", quality_json(fc.quality)},
        {"mu_s", {{"mean", opt(fc.mu_s_mean)}, {"std", opt(fc.mu_s_std)}, {"from_slope", opt(fc.mu_s_from_slope)}}}}},
      {"flux_scaling",
       {{"equation", "Eq:scaling"}, {"rows", flux_rows}, {"quality", quality_json(fl.quality)}, {"onset_fit", onset}}}};
}

json sweep_jobs_json(std::int64_t sweep_id, const std::vector<store::SweepJobRow>& jobs) {
  json rows = json::array();
  for (const auto& job : jobs) {
    const bool failed = job.state == store::JobState::failed;
    rows.push_back(
        {{"job_id", job.id},
         {"state", store::job_state_name(job.state)},
         {"phi0", job.phi0},
         {"H", job.H},
         {"f", job.f},
         {"seed", job.seed ? json(*job.seed) : json(nullptr)},
         {"attempts", job.attempts},
         {"max_attempts", job.max_attempts},
         {"status", job.status.empty() ? json(nullptr) : json(job.status)},
         {"Q", opt(job.Q)},
         {"Q_err", opt(job.Q_err)},
         {"reason", failed && !job.last_error.empty() ? json(job.last_error) : json(nullptr)},
         {"unstable_quantity", job.unstable_quantity.empty() ? json(nullptr) : json(job.unstable_quantity)}});
  }
  return {{"sweep_id", sweep_id}, {"jobs", rows}};
}

json job_json(const store::JobDetail& detail) {
  const auto& job = detail.job;
  json events = json::array();
  for (const auto& e : detail.events) {
    events.push_back(
        {{"at", e.at}, {"from", e.from_state}, {"to", e.to_state}, {"reason", e.reason}, {"worker", e.worker}});
  }
  // A job or result from before physics versions (store schema 1) is labelled so.
  auto version = [](const std::optional<int>& v) { return v ? json(*v) : json("pre-versioning"); };
  return {{"id", job.id},
          {"hash", job.hash},
          {"family_hash", job.family_hash},
          {"physics_version", version(job.physics_version)},
          {"result_physics_version", job.result_json.empty() ? json(nullptr) : version(job.result_physics_version)},
          {"scene", parse_or(job.scene_json, json::object())},
          {"state", store::job_state_name(job.state)},
          {"priority", job.priority},
          {"attempts", job.attempts},
          {"max_attempts", job.max_attempts},
          {"owner", job.owner},
          {"lease_expires_at", opt(job.lease_expires_at)},
          {"stop_requested", job.stop_requested},
          {"progress", parse_or(job.progress_json, json::object())},
          {"result", parse_or(job.result_json, json(nullptr))},
          {"last_error", job.last_error},
          {"created_at", job.created_at},
          {"updated_at", job.updated_at},
          {"sweeps", detail.sweep_ids},
          {"events", events}};
}

std::string metrics_text(store::JobStore& store) {
  const auto m = store.metrics();
  // Particle-steps per second: the last heartbeat rate of every running job, each counted once.
  const double rate = m.particle_steps_per_s;
  std::ostringstream out;
  out.precision(17);
  out << "# HELP jamflow_jobs Jobs in the store by state.\n# TYPE jamflow_jobs gauge\n";
  out << "jamflow_jobs{state=\"queued\"} " << m.jobs.queued << "\n";
  out << "jamflow_jobs{state=\"running\"} " << m.jobs.running << "\n";
  out << "jamflow_jobs{state=\"done\"} " << m.jobs.done << "\n";
  out << "jamflow_jobs{state=\"failed\"} " << m.jobs.failed << "\n";
  out << "jamflow_jobs{state=\"cancelled\"} " << m.jobs.cancelled << "\n";
  out << "# HELP jamflow_sweeps Sweeps in the store.\n# TYPE jamflow_sweeps gauge\njamflow_sweeps " << m.sweeps << "\n";
  out << "# HELP jamflow_workers_alive Workers seen within the last 60 s and not stopped.\n"
         "# TYPE jamflow_workers_alive gauge\njamflow_workers_alive "
      << m.workers_alive << "\n";
  out << "# HELP jamflow_families_prepared Scene families with a prepared checkpoint.\n"
         "# TYPE jamflow_families_prepared gauge\njamflow_families_prepared "
      << m.families_prepared << "\n";
  out << "# HELP jamflow_particle_steps_per_second Sum of the running jobs' last reported rates.\n"
         "# TYPE jamflow_particle_steps_per_second gauge\njamflow_particle_steps_per_second "
      << rate << "\n";
  return out.str();
}

}  // namespace jamflow::http
