// Least-squares fit of the jammed-state pressure, P = B (phi0 - phi_c), and the threshold phi_c.
// Part of jamflow_analysis (see analysis.hpp for units and the paper's equations).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "jamflow/analysis/threshold.hpp"

namespace jamflow::analysis {

// ---- pressure: P = B (phi0 - phi_c) ----

struct PressurePoint {
  double phi0 = 0.0;
  double P = 0.0;
  double P_err = 0.0;  // 0 when unknown
};

// Ordinary least squares of P = a + b phi0 over the points with P > P_th (the jammed side, where
// Eq. Lim:Pi applies) and phi0 in [fit_min, fit_max] when given; B = b, phi_c = -a/b.
// Uncertainties are one standard error from the residual variance s^2 (X^T X)^-1 with
// s^2 = RSS/(n - 2); phi_c_err propagates the full covariance of (a, b). With exactly 2 points
// the line is exact and the errors are 0. ok is false (reason says why) with fewer than 2
// points in range or B <= 0.
struct PressureFit {
  bool ok = false;
  std::string reason;
  double B = 0.0, B_err = 0.0;
  double phi_c = 0.0, phi_c_err = 0.0;
  double residual_rms = 0.0;
  int points_used = 0;
  double range_min = 0.0, range_max = 0.0;  // phi0 range of the points used
  double P_min = k_pressure_threshold;      // points need P > P_min
};
struct PressureFitOptions {
  std::optional<double> fit_min;
  std::optional<double> fit_max;
};
PressureFit fit_pressure(const std::vector<PressurePoint>& points, const PressureFitOptions& options = {});

// phi_c by the threshold rule: the smallest phi0 with P > P_th.
Crossing threshold_phi_c(const std::vector<PressurePoint>& points);

// ---- the finite-size shift: phi_c(H) = phi_c_inf - c/H ----

// One channel's phi_c with its one-standard-error uncertainty (e.g. fit_pressure's).
struct ChannelPhiC {
  double H = 0.0;
  double phi_c = 0.0;
  double phi_c_err = 0.0;
};

// Weighted least squares of phi_c(H) = phi_c_inf - c/H over the channels, weights
// w_i = 1/sigma_i^2 (the straight line y = a + b x in x = 1/H; a = phi_c_inf, c = -b): with
// X = [1, 1/H_i], W = diag(w_i), (a, b) = (X^T W X)^-1 X^T W y and cov = s (X^T W X)^-1, where
// chi2 = sum w_i (y_i - a - b x_i)^2 and s = max(1, chi2/(n - 2)) (the per-channel errors are
// taken as known; when the points scatter more than they allow, the covariance is scaled up by
// the reduced chi2, the Particle Data Group's scale factor S^2: PDG, Review of Particle Physics,
// Introduction, "Procedures", sec. 5.2.2). With exactly 2 channels the line is exact and s = 1.
// interval95 = phi_c_inf -+ 1.96 phi_c_inf_err (normal errors). ok is false (reason says why)
// with fewer than 2 channels, 2 equal H, or a channel whose phi_c_err is not > 0 (a 2-point
// pressure fit has no error of its own and cannot be weighted).
struct FiniteSizeFit {
  bool ok = false;
  std::string reason;
  double phi_c_inf = 0.0, phi_c_inf_err = 0.0;
  double c = 0.0, c_err = 0.0;
  double interval95_low = 0.0, interval95_high = 0.0;
  double chi2 = 0.0;
  int dof = 0;
  double scale = 1.0;  // s above
  int channels_used = 0;
};
FiniteSizeFit fit_finite_size(const std::vector<ChannelPhiC>& channels);

}  // namespace jamflow::analysis
