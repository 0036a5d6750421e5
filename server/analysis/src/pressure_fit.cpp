// Least-squares fit of the jammed-state pressure, P = B (phi0 - phi_c) (paper, Eq. Lim:Pi).
#include <algorithm>
#include <cmath>
#include <string>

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

FiniteSizeFit fit_finite_size(const std::vector<ChannelPhiC>& channels) {
  FiniteSizeFit fit;
  std::vector<ChannelPhiC> used;
  for (const auto& channel : channels) {
    if (!(channel.H > 0.0) || !std::isfinite(channel.phi_c)) continue;
    if (!(channel.phi_c_err > 0.0) || !std::isfinite(channel.phi_c_err)) {
      fit.reason = "the channel H = " + std::to_string(channel.H) +
                   " has no positive phi_c error (a pressure fit over 2 points is exact), so it cannot be weighted";
      return fit;
    }
    used.push_back(channel);
  }
  fit.channels_used = static_cast<int>(used.size());
  if (used.size() < 2) {
    fit.reason = "the fit of phi_c(H) = phi_c_inf - c/H needs phi_c at 2 or more H, got " + std::to_string(used.size());
    return fit;
  }
  const auto n = static_cast<Eigen::Index>(used.size());
  Eigen::MatrixXd X(n, 2);
  Eigen::VectorXd y(n), w(n);
  double H_min = used.front().H, H_max = used.front().H;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& channel = used[static_cast<std::size_t>(i)];
    X(i, 0) = 1.0;
    X(i, 1) = 1.0 / channel.H;
    y(i) = channel.phi_c;
    w(i) = 1.0 / (channel.phi_c_err * channel.phi_c_err);
    H_min = std::min(H_min, channel.H);
    H_max = std::max(H_max, channel.H);
  }
  if (!(H_max > H_min)) {
    fit.reason = "the fit of phi_c(H) = phi_c_inf - c/H needs 2 or more distinct H";
    return fit;
  }
  const Eigen::Matrix2d XtWX = X.transpose() * w.asDiagonal() * X;
  const Eigen::Matrix2d inverse = XtWX.inverse();
  const Eigen::Vector2d coef = inverse * (X.transpose() * w.asDiagonal() * y);
  const Eigen::VectorXd residual = y - X * coef;
  fit.chi2 = residual.cwiseProduct(residual).dot(w);
  fit.dof = static_cast<int>(n) - 2;
  fit.scale = fit.dof > 0 ? std::max(1.0, fit.chi2 / fit.dof) : 1.0;
  const Eigen::Matrix2d cov = fit.scale * inverse;
  fit.ok = true;
  fit.phi_c_inf = coef(0);
  fit.phi_c_inf_err = std::sqrt(cov(0, 0));
  fit.c = -coef(1);
  fit.c_err = std::sqrt(cov(1, 1));
  fit.interval95_low = fit.phi_c_inf - 1.96 * fit.phi_c_inf_err;
  fit.interval95_high = fit.phi_c_inf + 1.96 * fit.phi_c_inf_err;
  return fit;
}

}  // namespace jamflow::analysis
