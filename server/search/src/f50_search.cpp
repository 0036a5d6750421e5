// The f50 fc_search's state from the store's jobs, and its /fc answer.
#include "jamflow/search/f50_search.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include "jamflow/analysis/analysis.hpp"

namespace jamflow::search {

namespace {

nlohmann::json opt(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

bool finished(const std::string& state) { return state != "run" && state != "waiting"; }

// An answered run as the estimator reads it: its side, and its steady Q in units of Q_th where
// the steady rule measured it (flowing or below the threshold; not a classified, arrested,
// capped or unsettled run), which the estimator uses near Q_th (analysis/f50_estimate.hpp).
analysis::SampleRun sample_of(const JobPoint& p, double Q_th) {
  const bool flows = p.above_threshold(Q_th);
  const bool measured = p.stop_reason == "steady" && (p.status == "flowing" || p.status == "below_threshold") &&
                        p.Q > 0.0 && std::isfinite(p.Q);
  return {p.f, p.seed, flows, measured ? std::optional<double>(p.Q / Q_th) : std::nullopt};
}

}  // namespace

nlohmann::json f50_estimate_json(const analysis::F50Estimate& e) {
  auto number = [&](double x) { return e.ok ? nlohmann::json(x) : nlohmann::json(nullptr); };
  return {{"f_c", number(e.f_c)},
          {"ci_low", number(e.ci_low)},
          {"ci_high", number(e.ci_high)},
          {"w", number(e.w)},
          {"half_width", number(e.half_width)},
          {"bounded", e.ok ? nlohmann::json(e.bounded) : nlohmann::json(nullptr)},
          {"runs", e.runs},
          {"seeds", e.seeds},
          {"flowing", e.flowing},
          {"steady_Q_runs", e.steady_Q_runs},
          {"Q_slope", e.steady_Q_runs > 0 ? nlohmann::json(e.Q_slope) : nlohmann::json(nullptr)},
          {"estimate_reason", e.reason}};
}

analysis::F50Estimate grid_f50(double H, const std::vector<const JobPoint*>& series) {
  std::vector<analysis::SampleRun> runs;
  const double Q_th = analysis::flux_threshold(H);
  for (const auto* p : series) {
    if (p->f > 0.0 && p->answered() && !p->replica) runs.push_back(sample_of(*p, Q_th));
  }
  if (runs.empty()) return {};
  return analysis::estimate_f50(runs, analysis::prior_of_runs(runs));
}

SeriesCriticalForce series_critical_force(const analysis::Crossing& bracket, const analysis::F50Estimate& f50) {
  if (f50.ok && f50.bounded && f50.seeds >= k_min_f50_seeds) return {"f50", f50.f_c, f50.ci_low, f50.ci_high};
  if (bracket.state == "bracketed") return {"bracket", bracket.crossing, std::nullopt, std::nullopt};
  return {"none", std::nullopt, std::nullopt, std::nullopt};
}

nlohmann::json series_critical_force_json(const SeriesCriticalForce& critical) {
  auto number = [](const std::optional<double>& x) { return x ? nlohmann::json(*x) : nlohmann::json(nullptr); };
  return {{"rule", critical.rule},
          {"f_c", number(critical.f_c)},
          {"ci_low", number(critical.ci_low)},
          {"ci_high", number(critical.ci_high)}};
}

F50SearchState evaluate_f50_search(const FcSearchRequest& request, const std::vector<JobPoint>& points, bool cancelled,
                                   std::int64_t free_workers) {
  F50SearchState out;
  out.request = request;
  const auto by_series = points_by_series(points);
  out.jobs_used = static_cast<std::int64_t>(points.size());
  for (const auto& [key, jobs] : by_series) {
    // A run and the runs it supersedes at the same force and seed (a bisection record's
    // classified run and its full-rule confirmation: one trajectory) answer once.
    const auto superseded = sweep::superseded_points(jobs);
    F50Series s;
    s.phi0 = key.first;
    s.H = key.second;
    const double Q_th = analysis::flux_threshold(s.H);
    bool pi_pending = false;
    std::string failure;
    for (const auto* p : jobs) {
      if (p->f == 0.0) {
        if (p->state == store::JobState::done && p->Pi) s.Pi = p->Pi;
        pi_pending = pi_pending || p->pending();
        if (p->state == store::JobState::failed || p->state == store::JobState::cancelled) {
          failure = "the f = 0 job " + std::to_string(p->id) + " that measures Pi(phi0) did not finish: " +
                    (p->last_error.empty() ? store::job_state_name(p->state) : p->last_error);
        }
        continue;
      }
      if (superseded.contains(p)) continue;
      F50Run run{p->id, p->f,           p->seed, "", p->has_result ? p->status : store::job_state_name(p->state),
                 p->Q,  p->classified()};
      s.runs.seeds_used.push_back(p->seed);
      if (p->pending()) {
        s.runs.pending_f.push_back(p->f);
      } else if (p->answered()) {
        s.runs.answered.push_back(sample_of(*p, Q_th));
        run.side = s.runs.answered.back().flows ? "above" : "below";
      } else {
        ++s.runs.unanswered;
      }
      s.listed.push_back(std::move(run));
    }
    if (s.Pi && *s.Pi > 0.0) {
      s.f_estimate = analysis::continuum_fc(request.mu_s, *s.Pi, s.phi0, s.H);
      s.runs.f_estimate = *s.f_estimate;
    }
    if (cancelled) {
      s.state = "cancelled";
      s.reason = "the sweep was cancelled";
    } else if (request.bisection_record) {
      s.state = "stopped";
      s.reason = "a search of the bisection method (removed 2026-12-25; one seed): its runs answer through the f50 "
                 "estimator and it runs no more; submit an f50 fc_search for fresh seeds";
    } else if (!failure.empty()) {
      s.state = "failed";
      s.reason = failure;
    } else if (!s.Pi) {
      s.state = pi_pending ? "waiting" : "failed";
      s.reason = pi_pending ? "the f = 0 job that measures Pi(phi0) is queued or running"
                            : "the f = 0 result has no relaxed.plate_pressure";
    } else if (!(*s.Pi > 0.0)) {
      s.state = "failed";
      s.reason = "Pi(phi0) = " + std::to_string(*s.Pi) + " is not positive: phi0 is below jamming, so f_c = 0";
    }
    out.series.push_back(std::move(s));
  }
  // The free workers shared out among the series that may run; the rest only report.
  const auto active = static_cast<std::int64_t>(
      std::count_if(out.series.begin(), out.series.end(), [](const F50Series& s) { return s.state.empty(); }));
  std::int64_t spare = std::max<std::int64_t>(0, free_workers);
  std::int64_t left = active;
  for (auto& s : out.series) {
    if (s.state.empty()) {
      const std::int64_t share = left > 0 ? (spare + left - 1) / left : 0;
      s.round = next_round(request.design, s.runs, request.seed_pool, static_cast<int>(share));
      spare = std::max<std::int64_t>(0, spare - static_cast<std::int64_t>(s.round.runs.size()));
      --left;
      s.state = phase_name(s.round.phase);
      s.reason = s.round.reason;
    } else if (!s.runs.answered.empty()) {
      // A failed, cancelled or recorded (bisection) series still reports what its runs say.
      const auto prior = s.f_estimate
                             ? analysis::prior_around(*s.f_estimate, request.design.f_min, request.design.f_max)
                             : analysis::prior_of_runs(s.runs.answered);
      s.round.estimate = analysis::estimate_f50(s.runs.answered, prior);
    }
  }
  const auto any = [&](auto predicate) { return std::any_of(out.series.begin(), out.series.end(), predicate); };
  if (cancelled) {
    out.state = "cancelled";
  } else if (any([](const F50Series& s) { return !finished(s.state); })) {
    out.state = "running";
  } else if (any([](const F50Series& s) { return s.state == "failed"; })) {
    out.state = "failed";
  } else if (any([](const F50Series& s) { return s.state == "stopped"; })) {
    out.state = "stopped";
  } else {
    out.state = "converged";
  }
  return out;
}

nlohmann::json f50_search_json(const F50SearchState& state, std::int64_t particle_steps_used) {
  nlohmann::json series = nlohmann::json::array();
  for (const auto& s : state.series) {
    nlohmann::json samples = nlohmann::json::array();
    for (const auto& r : s.listed) {
      samples.push_back({{"job", r.job},
                         {"f", r.f},
                         {"seed", r.seed},
                         {"side", r.side.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.side)},
                         {"status", r.status},
                         {"Q", r.side.empty() ? nlohmann::json(nullptr) : nlohmann::json(r.Q)},
                         {"classified", r.classified}});
    }
    nlohmann::json row = {{"phi0", s.phi0},          {"H", s.H},          {"state", s.state},
                          {"reason", s.reason},      {"Pi", opt(s.Pi)},   {"f_estimate", opt(s.f_estimate)},
                          {"jobs", s.listed.size()}, {"samples", samples}};
    row.update(f50_estimate_json(s.round.estimate));
    series.push_back(std::move(row));
  }
  nlohmann::json pool = state.request.seed_pool;
  return {{"method", sweep::k_fc_search_method},
          {"bisection_record", state.request.bisection_record},
          {"state", state.state},
          {"rule", k_f50_rule},
          {"ci", state.request.bisection_record ? nlohmann::json(nullptr) : nlohmann::json(state.request.design.ci)},
          {"max_jobs", state.request.design.max_jobs},
          {"mu_s", state.request.mu_s},
          {"classify", state.request.classify},
          {"pi_job", pi_job_name(state.request.pi_job)},
          {"seed_pool",
           {{"size", state.request.seed_pool.size()},
            {"first", state.request.seed_pool.front()},
            {"last", state.request.seed_pool.back()}}},
          {"series", series},
          {"jobs_used", state.jobs_used},
          {"particle_steps_used", particle_steps_used}};
}

}  // namespace jamflow::search
