// Least-squares fit of the jammed-state pressure, P = B (phi0 - phi_c) (paper, Eq. Lim:Pi).
#include <cmath>

#include <Eigen/Dense>

#include "jamflow/analysis/pressure_fit.hpp"

namespace jamflow::analysis {

PressureFit fit_pressure(const std::vector<PressurePoint>& points, const PressureFitOptions& options) {
  PressureFit fit;
  std::vector<PressurePoint> used;
  for (const auto& p : points) {
    if (!(p.P > fit.P_min) || !std::isfinite(p.phi0)) continue;
    if (options.fit_min && p.phi0 < *options.fit_min) continue;
    if (options.fit_max && p.phi0 > *options.fit_max) continue;
    used.push_back(p);
  }
  fit.points_used = static_cast<int>(used.size());
  if (used.size() < 2) {
    fit.reason = "the fit needs at least 2 points with P > 1e-5 in the fit range, got " + std::to_string(used.size());
    return fit;
  }
  const auto n = static_cast<Eigen::Index>(used.size());
  Eigen::MatrixXd X(n, 2);
  Eigen::VectorXd y(n);
  fit.range_min = used.front().phi0;
  fit.range_max = used.front().phi0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& p = used[static_cast<std::size_t>(i)];
    X(i, 0) = 1.0;
    X(i, 1) = p.phi0;
    y(i) = p.P;
    fit.range_min = std::min(fit.range_min, p.phi0);
    fit.range_max = std::max(fit.range_max, p.phi0);
  }
  if (!(fit.range_max > fit.range_min)) {
    fit.reason = "the fit needs at least 2 distinct phi0 values with P > 1e-5";
    return fit;
  }
  const Eigen::Matrix2d XtX = X.transpose() * X;
  const Eigen::Vector2d coef = XtX.ldlt().solve(X.transpose() * y);
  const Eigen::VectorXd residual = y - X * coef;
  const double rss = residual.squaredNorm();
  fit.residual_rms = std::sqrt(rss / static_cast<double>(n));
  const double a = coef(0), b = coef(1);
  if (!(b > 0.0)) {
    fit.reason = "the fitted slope B is not positive (" + std::to_string(b) + "): pressure does not grow with phi0";
    return fit;
  }
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  if (n > 2) cov = (rss / static_cast<double>(n - 2)) * XtX.inverse();
  fit.ok = true;
  fit.B = b;
  fit.B_err = std::sqrt(cov(1, 1));
  fit.phi_c = -a / b;
  // Gradient of phi_c = -a/b with respect to (a, b).
  const Eigen::Vector2d grad(-1.0 / b, a / (b * b));
  fit.phi_c_err = std::sqrt(std::max(0.0, grad.dot(cov * grad)));
  return fit;
}

Crossing threshold_phi_c(const std::vector<PressurePoint>& points) {
  std::vector<CurvePoint> curve;
  curve.reserve(points.size());
  for (const auto& p : points) curve.push_back({p.phi0, p.P});
  return threshold_crossing(std::move(curve), k_pressure_threshold);
}

}  // namespace jamflow::analysis
