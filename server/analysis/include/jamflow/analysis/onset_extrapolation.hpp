// Onset extrapolation for the f_c search: sqrt(Q) linear in f above onset, fitted on settled
// runs well above the threshold and extrapolated down to Q_th.
// Part of jamflow_analysis (see analysis.hpp for units and the paper's equations).
#pragma once

#include <string>
#include <vector>

#include "jamflow/analysis/threshold.hpp"

namespace jamflow::analysis {

// A run enters the fit only when its Q is at least this many times Q_th (the issue's "well
// above f_c": there the flow settles fast and sqrt(Q) is far from the threshold's noise).
inline constexpr double k_onset_min_Q_ratio = 10.0;
// The fit keeps the smallest forces among those: the line holds just above onset, and its
// curvature grows with f, so the points nearest the threshold are the ones to trust.
inline constexpr int k_onset_max_points = 4;

// Eq:scaling with Q(x) = alpha (beta x - 1)^2 near onset (x = f H/(phi0 - phi_c)) makes
// sqrt(Q) linear in f at fixed (phi0, H): sqrt(Q) = b (f - f_zero). The fit gives
// f_threshold, where that line reaches sqrt(Q_th), with a 95 % interval.
struct OnsetExtrapolation {
  bool ok = false;  // false: too few points or no rising line; reason says which
  std::string reason;
  int points = 0;            // runs the fit used
  double f_threshold = 0.0;  // where the line gives Q = Q_th: the onset's estimate of f_c
  double f_low = 0.0;        // 95 % interval of f_threshold (the normal quantile while the
  double f_high = 0.0;       //  errors are Q_err's, Student t of the dof once chi2/dof > 1)
  double f_zero = 0.0;       // where the line gives Q = 0: the model's onset
  double slope = 0.0;        // d sqrt(Q)/df and its standard error
  double slope_err = 0.0;
  double chi2_per_dof = 0.0;  // 0 with two points (no residual to judge the line by)
};

// `settled`: finished runs whose Q is a measurement (stopped by the steady rule; never a
// classified, unsettled, jammed or unstable run: the caller filters). Weighted least squares of
// sqrt(Q) on f with sigma = Q_err/(2 sqrt(Q)) (at least 0.5 % of sqrt(Q)); the covariance is
// scaled by chi2/dof when that exceeds 1 (errors that the scatter shows too small; the
// quantile is then Student's t), and the interval is the delta method's. Throws std::invalid_argument for H <= 0.
OnsetExtrapolation extrapolate_onset(double H, const std::vector<FluxPoint>& settled);

// Probes: forces well above the bracket [f_low, f_high], run to the steady rule, so that the
// onset fit gets its two points when the search's own runs give fewer (classified runs are
// not measurements). At k_onset_probe_factors x the bracket's centre in log f (about 10-50 Q_th
// there when f_c lies in the bracket), and never below k_onset_probe_above_f_high^(k + 1) f_high
// for the k-th probe (a wide bracket's centre may lie far below its top); at most two per series over the whole search
// (`probes_done` counts those already run), none once the fit has two points or the bracket
// is within 3 rel_tol of converging (bisection is then as cheap).
inline constexpr double k_onset_probe_factors[] = {1.6, 2.0};
inline constexpr double k_onset_probe_above_f_high = 1.2;
std::vector<double> onset_probe_forces(const OnsetExtrapolation& fit, double f_low, double f_high, int probes_done,
                                       double rel_tol);

}  // namespace jamflow::analysis
