// The two scaling collapses of the paper (Eq. Eq:scaling_fc and Eq. Eq:scaling) and their quality.
#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <utility>

#include <Eigen/Dense>

#include "jamflow/analysis/collapse.hpp"

namespace jamflow::analysis {

namespace {

// The usable points of a series as (ln x, ln y), sorted by ln x.
std::vector<std::pair<double, double>> log_points(const Series& series) {
  std::vector<std::pair<double, double>> out;
  for (const auto& p : series.points) {
    if (p.x > 0.0 && p.y > 0.0 && std::isfinite(p.x) && std::isfinite(p.y)) {
      out.emplace_back(std::log(p.x), std::log(p.y));
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Piecewise-linear interpolation of a sorted curve at u inside its range.
double interpolate(const std::vector<std::pair<double, double>>& curve, double u) {
  auto hi = std::lower_bound(curve.begin(), curve.end(), u,
                             [](const std::pair<double, double>& p, double value) { return p.first < value; });
  if (hi == curve.begin()) return hi->second;
  if (hi == curve.end()) return std::prev(hi)->second;
  auto lo = std::prev(hi);
  const double width = hi->first - lo->first;
  if (width <= 0.0) return 0.5 * (lo->second + hi->second);
  const double t = (u - lo->first) / width;
  return lo->second + t * (hi->second - lo->second);
}

}  // namespace

CollapseQuality collapse_quality(const std::vector<Series>& series) {
  std::vector<std::vector<std::pair<double, double>>> curves;
  curves.reserve(series.size());
  for (const auto& s : series) curves.push_back(log_points(s));
  CollapseQuality out;
  double sum = 0.0;
  for (std::size_t i = 0; i < curves.size(); ++i) {
    for (std::size_t j = 0; j < curves.size(); ++j) {
      if (i == j || curves[j].size() < 2) continue;
      const double lo = curves[j].front().first, hi = curves[j].back().first;
      for (const auto& [u, v] : curves[i]) {
        if (u < lo || u > hi) continue;
        const double d = v - interpolate(curves[j], u);
        sum += d * d;
        ++out.comparisons;
      }
    }
  }
  if (out.comparisons > 0) out.rms_log_scatter = std::sqrt(sum / static_cast<double>(out.comparisons));
  return out;
}

FcCollapse fc_collapse(const std::vector<FcInput>& inputs, const CriticalFraction& phi_c, std::optional<double> B) {
  FcCollapse out;
  for (const auto& in : inputs) {
    FcRow row{in.phi0, in.H, in.phi0 - phi_c.at(in.H), in.f_c * in.H, std::nullopt};
    std::optional<double> Pi = in.Pi;
    if ((!Pi || !(*Pi > 0.0)) && B && row.dphi > 0.0) Pi = *B * row.dphi;
    if (Pi && *Pi > 0.0) row.mu_s = in.f_c * k_rho_s * in.phi0 * in.H / (2.0 * *Pi);
    out.rows.push_back(row);
  }
  std::sort(out.rows.begin(), out.rows.end(),
            [](const FcRow& a, const FcRow& b) { return std::pair(a.H, a.phi0) < std::pair(b.H, b.phi0); });

  // Slope through the origin: minimises sum (fcH - s dphi)^2, s = sum(dphi fcH)/sum(dphi^2).
  double sxx = 0.0, sxy = 0.0;
  std::vector<const FcRow*> used;
  for (const auto& row : out.rows) {
    if (row.dphi > 0.0 && row.fcH > 0.0) {
      sxx += row.dphi * row.dphi;
      sxy += row.dphi * row.fcH;
      used.push_back(&row);
    }
  }
  out.slope_points = static_cast<int>(used.size());
  if (!used.empty()) {
    const double s = sxy / sxx;
    out.slope = s;
    double rss = 0.0, log_sum = 0.0;
    for (const auto* row : used) {
      const double r = row->fcH - s * row->dphi;
      rss += r * r;
      const double l = std::log(row->fcH / (s * row->dphi));
      log_sum += l * l;
    }
    out.slope_err = used.size() > 1 ? std::sqrt(rss / static_cast<double>(used.size() - 1) / sxx) : 0.0;
    out.slope_rms_log = std::sqrt(log_sum / static_cast<double>(used.size()));
    if (B && *B > 0.0) out.mu_s_from_slope = s * k_rho_s * phi_c.common / (2.0 * *B);
  }

  std::map<double, Series> by_H;
  for (const auto& row : out.rows) {
    auto& s = by_H[row.H];
    s.label = "H=" + std::to_string(row.H);
    s.points.push_back({row.dphi, row.fcH});
  }
  std::vector<Series> series;
  series.reserve(by_H.size());
  for (auto& [H, s] : by_H) series.push_back(std::move(s));
  out.quality = collapse_quality(series);

  std::vector<double> mus;
  for (const auto& row : out.rows) {
    if (row.mu_s) mus.push_back(*row.mu_s);
  }
  if (!mus.empty()) {
    double mean = 0.0;
    for (double m : mus) mean += m;
    mean /= static_cast<double>(mus.size());
    double var = 0.0;
    for (double m : mus) var += (m - mean) * (m - mean);
    out.mu_s_mean = mean;
    out.mu_s_std = mus.size() > 1 ? std::sqrt(var / static_cast<double>(mus.size() - 1)) : 0.0;
  }
  return out;
}

FluxCollapse flux_collapse(const std::vector<FluxSeriesInput>& inputs, const CriticalFraction& phi_c, double eps_max) {
  FluxCollapse out;
  out.onset.eps_max = eps_max;
  std::vector<Series> series;
  std::vector<std::pair<double, double>> onset;  // (x, sqrt(y))
  for (const auto& in : inputs) {
    const double dphi = in.phi0 - phi_c.at(in.H);
    if (!(dphi > 0.0) || !(in.H > 0.0)) continue;
    const double Q_th = flux_threshold(in.H);
    Series s;
    s.label = "phi0=" + std::to_string(in.phi0) + ",H=" + std::to_string(in.H);
    for (const auto& p : in.points) {
      FluxRow row{in.phi0, in.H, p.f, p.Q, p.f * in.H / dphi, p.Q / (in.H * in.H * std::sqrt(dphi))};
      out.rows.push_back(row);
      if (p.Q > Q_th) {
        s.points.push_back({row.x, row.y});
        if (in.f_c && *in.f_c > 0.0) {
          const double eps = (p.f - *in.f_c) / *in.f_c;
          if (eps > 0.0 && eps <= eps_max) onset.emplace_back(row.x, std::sqrt(row.y));
        }
      }
    }
    series.push_back(std::move(s));
  }
  std::sort(out.rows.begin(), out.rows.end(), [](const FluxRow& a, const FluxRow& b) {
    return std::tuple(a.phi0, a.H, a.f) < std::tuple(b.phi0, b.H, b.f);
  });
  out.quality = collapse_quality(series);

  out.onset.points_used = static_cast<int>(onset.size());
  if (onset.size() < 2) {
    out.onset.reason =
        "the onset fit needs at least 2 flowing points with 0 < (f - f_c)/f_c <= " + std::to_string(eps_max) +
        ", got " + std::to_string(onset.size());
    return out;
  }
  const auto n = static_cast<Eigen::Index>(onset.size());
  Eigen::MatrixXd X(n, 2);
  Eigen::VectorXd y(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    X(i, 0) = onset[static_cast<std::size_t>(i)].first;
    X(i, 1) = 1.0;
    y(i) = onset[static_cast<std::size_t>(i)].second;
  }
  const Eigen::Matrix2d XtX = X.transpose() * X;
  if (std::abs(XtX.determinant()) <= 1e-300) {
    out.onset.reason = "the onset fit needs at least 2 distinct x values";
    return out;
  }
  const Eigen::Vector2d coef = XtX.ldlt().solve(X.transpose() * y);
  const double a = coef(0), c = coef(1);
  if (!(c < 0.0) || !(a > 0.0)) {
    out.onset.reason = "sqrt(y) against x does not extrapolate to an onset at x > 0 (slope " + std::to_string(a) +
                       ", intercept " + std::to_string(c) + ")";
    return out;
  }
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  if (n > 2) cov = ((y - X * coef).squaredNorm() / static_cast<double>(n - 2)) * XtX.inverse();
  out.onset.ok = true;
  out.onset.alpha = c * c;
  out.onset.beta = -a / c;
  // alpha = c^2: d/dc = 2c. beta = -a/c: d/da = -1/c, d/dc = a/c^2.
  out.onset.alpha_err = std::abs(2.0 * c) * std::sqrt(cov(1, 1));
  const Eigen::Vector2d grad(-1.0 / c, a / (c * c));
  out.onset.beta_err = std::sqrt(std::max(0.0, grad.dot(cov * grad)));
  return out;
}

}  // namespace jamflow::analysis
