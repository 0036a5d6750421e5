// The adaptive design of an f_c search: which forces each round runs, on which fresh seeds, and
// when the search stops. Pure: the caller (the server's driver, a benchmark) reads the series'
// runs from wherever they are and submits what next_round returns.
//
// A round places its forces where they shrink the posterior variance of ln f_50 most (the Psi
// method's expected-information rule with the variance of the threshold as its loss: Kontsevich
// & Tyler, Vision Res. 39, 2729 (1999)), each force on a seed no run of the series has used, so
// every answered run is an independent sample (analysis/f50_estimate.hpp). Forces still running
// count as runs whose outcome is not known yet: the next ones go where they add most beside them.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "jamflow/analysis/f50_estimate.hpp"

namespace jamflow::search {

struct DesignOptions {
  // Stop when f_c's 95 % interval has a relative half-width (ci_high - ci_low)/(2 f_c) of at most
  // ci (and is bounded by runs on both sides).
  double ci = 0.1;
  // Forced runs per series (answered, running and failed together) before it stops unconverged.
  // 128: a band as wide as (0.85, 50, 50)'s (w = 0.2) needs 80-100 runs for ci 0.1, and the
  // searches that converge that late hold f_50 (docs/records/f50-max-jobs-2026-12-25).
  int max_jobs = 128;
  double f_min = 1e-9, f_max = 10.0;  // no force outside [f_min, f_max]
  // The lower end of the prior on w, in (0, 0.5); the estimator's default (analysis::F50Prior),
  // which /fc uses for grids as well. A benchmark's knob (bench/f50_coverage --w-low).
  double w_low = analysis::F50Prior{}.w_low;
};
// Throws std::invalid_argument naming the field (ci, max_jobs, f_min, f_max, w_low) and its range.
void validate(const DesignOptions& options);
inline constexpr double k_ci_min = 0.01, k_ci_max = 1.0;

// One series (phi0, H) as the design sees it.
struct SeriesRuns {
  double f_estimate = 0.0;                    // the continuum estimate (Eq:fc) the prior is centred on
  std::vector<analysis::SampleRun> answered;  // runs with a side of Q_th
  std::vector<double> pending_f;              // forces queued or running
  int unanswered = 0;                         // failed, cancelled or unstable runs: they count to max_jobs
  std::vector<std::uint64_t> seeds_used;      // every seed a forced run of the series has taken
};

enum class Phase {
  run,        // submit `runs`
  waiting,    // runs are in flight and nothing more is to be placed now
  converged,  // the interval meets ci
  stopped,    // max_jobs reached, or the seed pool is used up: the estimate is what it is
};
const char* phase_name(Phase phase);

struct Round {
  Phase phase = Phase::run;
  std::vector<std::pair<double, std::uint64_t>> runs;  // (f, fresh seed) to submit now
  analysis::F50Estimate estimate;                      // from the answered runs
  std::string reason;
};

// `seed_pool`: the seeds the series draws from, in order; each new run takes the first one not in
// seeds_used. `free_slots`: how many runs this round may start (free workers); a series with
// nothing in flight always gets one.
Round next_round(const DesignOptions& options, const SeriesRuns& series, std::span<const std::uint64_t> seed_pool,
                 int free_slots);

// `count` forces in ln f placed one after the other, each where the expected posterior variance
// of ln f_50 is least given `pending_ln_f` and the ones placed before it; inside [ln_f_min,
// ln_f_max]. Forces are rounded to 4 significant digits (5e-4 in ln f, far below any band).
std::vector<double> place_forces(const analysis::F50Posterior& posterior, std::span<const double> pending_ln_f,
                                 int count, double ln_f_min, double ln_f_max);

}  // namespace jamflow::search
