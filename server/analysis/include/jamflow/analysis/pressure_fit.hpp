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

}  // namespace jamflow::analysis
