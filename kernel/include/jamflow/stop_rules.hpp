// Stop rules: when a run has reached its steady state, or has jammed.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace jamflow {

// Mean and standard error of a time series by block averaging (Flyvbjerg & Petersen,
// J. Chem. Phys. 91, 461 (1989)): the series is cut into `blocks` equal blocks; when the
// blocks are longer than the correlation time their means are independent, so
// SE = std(block means) / sqrt(blocks). With 16 blocks the estimate of SE itself is good to
// about 18%, enough to decide a stop. The drift test compares the means of the two halves of
// the series against their combined error.
struct SeriesStatistics {
  double mean = 0.0;
  double standard_error = 0.0;
  double first_half_mean = 0.0;
  double second_half_mean = 0.0;
  double drift_error = 0.0;  // standard error of second_half_mean - first_half_mean
  std::size_t samples = 0;
};

SeriesStatistics block_statistics(const std::vector<double>& series, std::size_t begin, std::size_t end,
                                  std::size_t blocks = 16);

// The steady rule on the flux series: no drift (halves agree within 2.5 of their combined
// standard error, or within rel_tol of the mean) and SE / |mean| below rel_tol. The
// simulation adds a third condition: the window's x-momentum balance closes,
// |<F_plates,x> + M f| / (M f) < rel_tol, which a flow still speeding up or slowing down
// after the switch to f fails even when its Q looks flat.
bool is_steady(const SeriesStatistics& statistics, double rel_tol);

// (second half mean - first half mean) / |mean| of the window: how far Q still moves across it.
// NaN for an empty window or a zero mean.
double relative_drift(const SeriesStatistics& statistics);
// The steady rule's drift test failed: the halves differ by more than 2.5 of their combined
// standard error and by more than rel_tol of the mean.
bool is_drifting(const SeriesStatistics& statistics, double rel_tol);

// ---- the sequential threshold classifier (stop rule "classify") ----
// The f_c rule only needs the side of Q_th on which the steady Q lies. The classifier answers
// as soon as that is settled on the averaging window, or not at all:
//   1. separation: |mean - Q_th| >= k_classify_sigmas x SE (16-block standard error, blocks
//      longer than the correlation time once the window holds >= 64 samples); the test is
//      repeated at every chunk, so the bar is high (4 sigma one-sided is p ~ 3e-5 per look);
//   2. both half-means on the same side as the mean;
//   3. the decay check: the trend between the half-means (at their mid times t1 < t2), moved
//      k_classify_trend_sigmas of its error towards Q_th, projected to a horizon: above Q_th as
//      Q ~ t^-a through the half-means (a straight line in log-log), below it linear in ln t.
//      The horizon is where the full steady rule would end the run: k_classify_horizon_factor
//      x the window's end when the steady rule's drift test passes, max_time when it fails
//      (the full run then goes on). The projection must stay on the same side. A flow still
//      decaying towards Q_th, or a slow flow still speeding up towards it, is therefore not
//      classified early; the full steady rule then decides.
//   4. (in the simulation) the window's x-momentum balance |<F_plates,x> + M f|/(M f) closes
//      to 5 %: right after the switch from prep_force the flow is still slowing down (the
//      plates take out far more than M f), and a packing on its way to arrest shows Q far
//      above Q_th falling in a way no power law extrapolates (measured: without this check,
//      at H = 20 every force down to 1e-9 was classified above at t = 112).
enum class ThresholdSide : std::int32_t { undecided = 0, above = 1, below = 2 };
const char* threshold_side_name(ThresholdSide side);
inline constexpr double k_classify_sigmas = 4.0;
inline constexpr double k_classify_trend_sigmas = 2.0;
inline constexpr double k_classify_horizon_factor = 4.0;
// window_start and window_end: production times of the window's ends (window_start >= 0);
// rel_tol: the steady rule's. Returns the settled side, or undecided.
ThresholdSide classify_against_threshold(const SeriesStatistics& window, double window_start, double window_end,
                                         double max_time, double threshold, double rel_tol);

// The paper's flow threshold Q_th = 1e-4 (H/d0)^2 Q0 (section "Flow near jamming").
inline double flux_threshold(double H) { return 1e-4 * H * H; }

// Jammed: kinetic energy per disk below 1e-12 (speeds of order 1e-6 d0 sqrt(k/m0), ten orders
// below a flowing state's) and |Q| a thousandth of the flow threshold. Rattlers (caged disks
// without contacts) lose energy only in collisions, so their kinetic energy falls like 1/t^2:
// a much lower bound would be reached only after tens of thousands of time units.
inline constexpr double k_jammed_kinetic_per_disk = 1e-12;
inline constexpr double k_jammed_flux_fraction = 1e-3;
inline bool is_jammed(double kinetic_per_disk, double flux, double H) {
  return kinetic_per_disk < k_jammed_kinetic_per_disk && std::abs(flux) < k_jammed_flux_fraction * flux_threshold(H);
}

}  // namespace jamflow
