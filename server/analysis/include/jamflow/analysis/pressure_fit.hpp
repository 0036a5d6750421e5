// Least-squares fit of the jammed-state pressure Pi(phi0) (B and phi_c), the threshold phi_c and
// the finite-size fit of phi_c(H).
// Part of jamflow_analysis (see analysis.hpp for units and the paper's equations).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "jamflow/analysis/threshold.hpp"

namespace jamflow::analysis {

// ---- pressure: Pi = B (phi0 - phi_c) + C (phi0 - phi_c)^2 ----

struct PressurePoint {
  double phi0 = 0.0;
  double P = 0.0;
  double P_err = 0.0;  // 0 when unknown
};

// The fit's rule, as the API states it (written here once).
inline constexpr const char* k_pressure_fit_rule =
    "a phi0 level enters when every point there has P > P_th = 1e-5 (partly jammed levels are the finite-size "
    "rounding, not Lim:Pi) and phi0 is in [fit_min, fit_max]; with 3 or more levels and 4 or more points, least "
    "squares of P = B (phi0 - phi_c) + C (phi0 - phi_c)^2 with phi_c free (model quadratic: B is the slope at "
    "phi_c, the limit Eq. Lim:Pi states; Pi is convex above phi_c), otherwise, or when that curve has no root "
    "with a positive slope, of P = B (phi0 - phi_c) (model line); errors are one standard error from s^2 (X^T X)^-1, "
    "s^2 = RSS/dof; phi_c's 95 % interval is Fieller's "
    "(the phi where the fitted P is 0 within t_0.975,dof of its standard error), B's the delta method's "
    "B -+ t_0.975,dof B_err";

// Least squares of Pi(phi0) on the jammed side by k_pressure_fit_rule. In x = phi0 - phi_c the
// model is Pi = B x + C x^2 (paper, Eq. Lim:Pi is its limit x -> 0+: the convexity of Pi above
// phi_c is measured in docs/records/pressure-B-2026-12-25, where a straight line over
// phi0 - phi_c up to 0.065 gives B 0.48-0.55 against a slope at phi_c of 0.39-0.41). It is
// solved as the polynomial P = a + b u + c u^2 in u = phi0 - mean(phi0): phi_c is its root
// with positive slope, u_c = -2a/(b + sqrt(b^2 - 4ac)), B = sqrt(b^2 - 4ac) the slope there,
// C = c. With the covariance V = s^2 (X^T X)^-1 of (a, b, c) and g(u) = (1, u, u^2):
// phi_c_err = sqrt(g^T V g)/B at u_c and B_err = sqrt(grad^T V grad) with
// grad = (-2c, b, -2a)/B (the delta method); the 95 % interval of phi_c is the connected set
// of phi around phi_c where p(u)^2 <= t^2 g^T V g (Fieller's: exact for normal errors, as
// "p(u) = 0" is linear in (a, b, c)). With dof = 0 the curve is exact and every error is 0.
// The line (model "line", model_reason says why) is the same with c = 0; it is fitted with
// fewer than 3 levels or 4 points, and when the quadratic has no root with a positive slope
// (e.g. channels of several H pooled). ok is false (reason says why) with fewer than 2
// entering levels or a line whose slope is not positive.
struct PressureFit {
  bool ok = false;
  std::string reason;
  std::string model;         // "quadratic" or "line"
  std::string model_reason;  // why the line was fitted, when it was
  double B = 0.0, B_err = 0.0, B_low = 0.0, B_high = 0.0;
  double C = 0.0, C_err = 0.0;  // 0 for the line
  double phi_c = 0.0, phi_c_err = 0.0, phi_c_low = 0.0, phi_c_high = 0.0;
  bool phi_c_interval_bounded = true;  // false when Fieller's set reaches 0.5 away (phi_c_low/high are then that)
  double residual_rms = 0.0;
  int points_used = 0;
  int levels_used = 0;
  int dof = 0;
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
