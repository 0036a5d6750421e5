// Least-squares fit of the jammed-state pressure, Pi = B x + C x^2 in x = phi0 - phi_c (paper, Eq. Lim:Pi),
// the threshold phi_c and the finite-size fit of phi_c(H).
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>

#include <Eigen/Dense>

#include "jamflow/analysis/pressure_fit.hpp"
#include "jamflow/analysis/student_t.hpp"

namespace jamflow::analysis {

namespace {

// The points of the phi0 levels that enter (every point there jammed, phi0 in range), by phi0.
std::vector<PressurePoint> entering_points(const std::vector<PressurePoint>& points, const PressureFitOptions& options,
                                           double P_min, int& levels) {
  std::map<double, std::vector<PressurePoint>> by_level;
  for (const auto& p : points) {
    if (!std::isfinite(p.phi0) || !std::isfinite(p.P)) continue;
    if (options.fit_min && p.phi0 < *options.fit_min) continue;
    if (options.fit_max && p.phi0 > *options.fit_max) continue;
    by_level[p.phi0].push_back(p);
  }
  std::vector<PressurePoint> used;
  levels = 0;
  for (const auto& [phi0, level] : by_level) {
    if (!std::all_of(level.begin(), level.end(), [&](const PressurePoint& p) { return p.P > P_min; })) continue;
    ++levels;
    used.insert(used.end(), level.begin(), level.end());
  }
  return used;
}

// The fitted polynomial p(u) = sum_k theta_k u^k and its variance g^T V g at u.
double polynomial(const Eigen::VectorXd& theta, double u) {
  double value = 0.0;
  for (Eigen::Index k = theta.size() - 1; k >= 0; --k) value = value * u + theta(k);
  return value;
}
double polynomial_variance(const Eigen::MatrixXd& cov, double u) {
  Eigen::VectorXd g(cov.rows());
  for (Eigen::Index k = 0; k < g.size(); ++k) g(k) = std::pow(u, static_cast<double>(k));
  return g.dot(cov * g);
}

// One end of Fieller's set {u : p(u)^2 <= t^2 var p(u)} walking from the root u_c in `direction`
// in steps that start at `step` and grow by 5 % each (a far end costs tens of steps, not
// thousands); the boundary is refined by bisection. Returns nullopt when the set reaches `reach` away.
std::optional<double> fieller_end(const Eigen::VectorXd& theta, const Eigen::MatrixXd& cov, double t, double u_c,
                                  double step, double direction, double reach) {
  const auto inside = [&](double u) {
    const double p = polynomial(theta, u);
    return p * p <= t * t * polynomial_variance(cov, u);
  };
  double in = u_c;
  for (double out = u_c + direction * step; std::abs(out - u_c) <= reach; step *= 1.05, out += direction * step) {
    if (!inside(out)) {
      for (int i = 0; i < 60; ++i) {
        const double mid = 0.5 * (in + out);
        (inside(mid) ? in : out) = mid;
      }
      return 0.5 * (in + out);
    }
    in = out;
  }
  return std::nullopt;
}

// The least squares of one model (quadratic or line) over the entering points.
PressureFit fit_model(const std::vector<PressurePoint>& used, int levels, bool quadratic) {
  PressureFit fit;
  fit.levels_used = levels;
  fit.points_used = static_cast<int>(used.size());
  fit.model = quadratic ? "quadratic" : "line";
  const auto n = static_cast<Eigen::Index>(used.size());
  const Eigen::Index terms = quadratic ? 3 : 2;
  double mean = 0.0;
  for (const auto& p : used) mean += p.phi0 / static_cast<double>(n);
  Eigen::MatrixXd X(n, terms);
  Eigen::VectorXd y(n);
  fit.range_min = used.front().phi0;
  fit.range_max = used.back().phi0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& p = used[static_cast<std::size_t>(i)];
    const double u = p.phi0 - mean;
    for (Eigen::Index k = 0; k < terms; ++k) X(i, k) = std::pow(u, static_cast<double>(k));
    y(i) = p.P;
  }
  const Eigen::MatrixXd XtX = X.transpose() * X;
  const Eigen::VectorXd theta = XtX.ldlt().solve(X.transpose() * y);
  const double rss = (y - X * theta).squaredNorm();
  fit.residual_rms = std::sqrt(rss / static_cast<double>(n));
  fit.dof = static_cast<int>(n - terms);
  const double a = theta(0), b = theta(1), c = quadratic ? theta(2) : 0.0;
  const double discriminant = b * b - 4.0 * a * c;
  if (!(discriminant > 0.0) || !(b + std::sqrt(discriminant) > 0.0)) {
    fit.reason =
        quadratic ? "the fitted quadratic has no root with a positive slope: pressure does not grow with phi0"
                  : "the fitted slope B is not positive (" + std::to_string(b) + "): pressure does not grow with phi0";
    return fit;
  }
  fit.ok = true;
  fit.B = std::sqrt(discriminant);
  const double u_c = -2.0 * a / (b + fit.B);
  fit.phi_c = mean + u_c;
  fit.C = c;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Zero(terms, terms);
  if (fit.dof > 0) cov = (rss / static_cast<double>(fit.dof)) * XtX.inverse();
  Eigen::VectorXd grad(terms);
  grad(0) = -2.0 * c / fit.B;
  grad(1) = b / fit.B;
  if (quadratic) grad(2) = -2.0 * a / fit.B;
  fit.B_err = std::sqrt(std::max(0.0, grad.dot(cov * grad)));
  fit.C_err = quadratic ? std::sqrt(cov(2, 2)) : 0.0;
  fit.phi_c_err = std::sqrt(std::max(0.0, polynomial_variance(cov, u_c))) / fit.B;
  const double t = t_quantile_95(fit.dof);
  fit.B_low = fit.B - t * fit.B_err;
  fit.B_high = fit.B + t * fit.B_err;
  fit.phi_c_low = fit.phi_c_high = fit.phi_c;
  if (fit.phi_c_err > 0.0) {
    constexpr double k_reach = 0.5;  // in phi0: farther is no interval
    const double step = 0.25 * fit.phi_c_err;
    const auto low = fieller_end(theta, cov, t, u_c, step, -1.0, k_reach);
    const auto high = fieller_end(theta, cov, t, u_c, step, +1.0, k_reach);
    fit.phi_c_interval_bounded = low && high;
    fit.phi_c_low = mean + low.value_or(u_c - k_reach);
    fit.phi_c_high = mean + high.value_or(u_c + k_reach);
  }
  return fit;
}

}  // namespace

PressureFit fit_pressure(const std::vector<PressurePoint>& points, const PressureFitOptions& options) {
  int levels = 0;
  const std::vector<PressurePoint> used = entering_points(points, options, k_pressure_threshold, levels);
  if (levels < 2) {
    PressureFit fit;
    fit.levels_used = levels;
    fit.points_used = static_cast<int>(used.size());
    fit.reason = "the fit needs at least 2 phi0 levels where every point has P > 1e-5 in the fit range, got " +
                 std::to_string(levels) + " (" + std::to_string(used.size()) + " points)";
    return fit;
  }
  if (levels >= 3 && used.size() >= 4) {
    PressureFit quadratic = fit_model(used, levels, true);
    if (quadratic.ok) return quadratic;
    PressureFit line = fit_model(used, levels, false);
    line.model_reason = quadratic.reason + ": the line";
    return line;
  }
  PressureFit line = fit_model(used, levels, false);
  line.model_reason = "fewer than 3 entering phi0 levels or 4 points: the line";
  return line;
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
