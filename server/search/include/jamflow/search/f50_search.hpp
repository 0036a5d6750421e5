// The fc_search (method f50): each series' runs read from the store's jobs for the
// design (f50_design.hpp), its next round, and its /fc answer (docs/api.md).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "jamflow/analysis/f50_estimate.hpp"
#include "jamflow/analysis/threshold.hpp"
#include "jamflow/search/f50_design.hpp"
#include "jamflow/sweep/job_points.hpp"
#include "jamflow/sweep/sweep_request.hpp"

namespace jamflow::search {

using sweep::FcSearchRequest;
using sweep::JobPoint;

// One forced run of a series, as /fc lists it so that a user can refit.
struct F50Run {
  std::int64_t job = 0;
  double f = 0.0;
  std::uint64_t seed = 0;
  std::string side;    // "above" or "below" Q_th; "" while pending or without an answer
  std::string status;  // the result's status, or the job's state while it has none
  double Q = 0.0;
  bool classified = false;  // the classify rule answered the side (its Q is not a measurement)
};

struct F50Series {
  double phi0 = 0.0, H = 0.0;
  // waiting (for the f = 0 job, or runs in flight), run, converged, stopped, failed, cancelled
  std::string state;
  std::string reason;
  std::optional<double> Pi, f_estimate;
  SeriesRuns runs;  // the design's input
  Round round;      // its answer (state run: round.runs are submitted)
  std::vector<F50Run> listed;
};

struct F50SearchState {
  std::string state;  // running, converged, stopped, failed, cancelled
  FcSearchRequest request;
  std::vector<F50Series> series;
  std::int64_t jobs_used = 0;
};

// Pure: every series of an f50 search from its jobs; `free_workers` runs are shared out among
// the series that run (a series with nothing in flight always gets one). A bisection record's
// series are "stopped" at once: their runs give the estimate, and no round is placed.
F50SearchState evaluate_f50_search(const FcSearchRequest& request, const std::vector<JobPoint>& points, bool cancelled,
                                   std::int64_t free_workers);
// particle_steps_used: JobStore::computed_particle_steps of the search's group (the store's rule).
nlohmann::json f50_search_json(const F50SearchState& state, std::int64_t particle_steps_used);
// f_c, ci_low, ci_high, w, half_width, bounded, runs, seeds, flowing, reason of an estimate.
nlohmann::json f50_estimate_json(const analysis::F50Estimate& estimate);
// The estimate over a grid sweep's runs of one series (forces x seeds), so that a grid and a
// search give comparable f_c: the same estimator, its prior a factor 3 beyond the forces run.
analysis::F50Estimate grid_f50(double H, const std::vector<const JobPoint*>& series);

// A series' f_c as every analysis that reads one takes it (/collapse's f_c rows and the onset
// window of its flux fit, /fc's critical_force): its f_50 where the runs are independent
// samples enough to have one, else the bracket of the paper's threshold rule.
struct SeriesCriticalForce {
  std::string rule;                            // "f50", "bracket" or "none" (k_series_fc_rule says when)
  std::optional<double> f_c, ci_low, ci_high;  // the interval only under "f50"
};
inline constexpr int k_min_f50_seeds = 2;
inline constexpr const char* k_series_fc_rule =
    "f50: the series' f_50 and its 95 % interval (the f50 rule) where its runs cover at least 2 fresh seeds and the "
    "interval is bounded; bracket: otherwise the smallest f at which Q > Q_th, when a run at a smaller f is at or "
    "below Q_th (one seed's trajectory: one draw of a random variable, with no interval); none: neither";
SeriesCriticalForce series_critical_force(const analysis::Crossing& bracket, const analysis::F50Estimate& f50);
nlohmann::json series_critical_force_json(const SeriesCriticalForce& critical);

// The f50 rule, as /fc states it.
inline constexpr const char* k_f50_rule =
    "f_c is f_50, the force at which half of independent samples (fresh seeds: a new placement, preparation and "
    "trajectory) are above Q_th = 1e-4 (H/d0)^2 Q0 in their steady state: the posterior median of a logistic band "
    "P(flow | f) = 1/(1 + exp(-(ln f - ln f_50)/w)) over the runs' sides, with its 95 % equal-tailed credible "
    "interval (flat prior on ln f_50 over f_est/30 .. 30 f_est, p(w) ~ w^-1/2 on [0.04, 0.5], w marginalised); "
    "runs that share a seed weigh 1/n each; where a run of the series flowed steadily below Q_th, the steady Q of "
    "the runs within 0.3-3 Q_th enters too, as ln(Q/Q_th) = b (ln f - ln f_50) + b w eps with the band's logistic "
    "eps (b marginalised, p(b) ~ 1/b on [0.3, 30])";

}  // namespace jamflow::search
