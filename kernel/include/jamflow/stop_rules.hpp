// Stop rules: when a run has reached its steady state, or has jammed.
#pragma once

#include <cmath>
#include <cstddef>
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
