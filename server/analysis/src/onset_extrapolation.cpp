// Onset extrapolation: a weighted line through sqrt(Q) of settled runs well above Q_th.
#include "jamflow/analysis/onset_extrapolation.hpp"
#include "jamflow/analysis/student_t.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>

namespace jamflow::analysis {

OnsetExtrapolation extrapolate_onset(double H, const std::vector<FluxPoint>& settled) {
  const double Q_th = flux_threshold(H);  // throws for H <= 0
  OnsetExtrapolation out;
  std::vector<FluxPoint> used;
  for (const auto& p : settled) {
    if (p.f > 0.0 && std::isfinite(p.Q) && p.Q >= k_onset_min_Q_ratio * Q_th) used.push_back(p);
  }
  std::sort(used.begin(), used.end(), [](const FluxPoint& a, const FluxPoint& b) { return a.f < b.f; });
  if (used.size() > static_cast<std::size_t>(k_onset_max_points)) used.resize(k_onset_max_points);
  out.points = static_cast<int>(used.size());
  const bool distinct = used.size() >= 2 && used.front().f < used.back().f;
  if (!distinct) {
    out.reason =
        "the onset fit needs settled runs at two forces or more with Q >= " + std::to_string(k_onset_min_Q_ratio) +
        " Q_th; it has " + std::to_string(used.size());
    return out;
  }
  // Weighted line y = c + b (f - f_bar) about the weighted mean force, so c and b are uncorrelated.
  std::vector<double> y(used.size()), w(used.size());
  double sum_w = 0.0, sum_wf = 0.0;
  for (std::size_t i = 0; i < used.size(); ++i) {
    y[i] = std::sqrt(used[i].Q);
    const double sigma = std::max(used[i].Q_err / (2.0 * y[i]), 5e-3 * y[i]);
    w[i] = 1.0 / (sigma * sigma);
    sum_w += w[i];
    sum_wf += w[i] * used[i].f;
  }
  const double f_bar = sum_wf / sum_w;
  double sum_wy = 0.0, sum_wxx = 0.0, sum_wxy = 0.0;
  for (std::size_t i = 0; i < used.size(); ++i) {
    const double x = used[i].f - f_bar;
    sum_wy += w[i] * y[i];
    sum_wxx += w[i] * x * x;
    sum_wxy += w[i] * x * y[i];
  }
  const double c = sum_wy / sum_w, b = sum_wxy / sum_wxx;
  const int dof = static_cast<int>(used.size()) - 2;
  double chi2 = 0.0;
  for (std::size_t i = 0; i < used.size(); ++i) {
    const double r = y[i] - (c + b * (used[i].f - f_bar));
    chi2 += w[i] * r * r;
  }
  const double scale = dof > 0 ? std::max(1.0, chi2 / dof) : 1.0;
  const double var_c = scale / sum_w, var_b = scale / sum_wxx;
  out.slope = b;
  out.slope_err = std::sqrt(var_b);
  out.chi2_per_dof = dof > 0 ? chi2 / dof : 0.0;
  if (!(b > 0.0) || !std::isfinite(b)) {
    out.reason = "sqrt(Q) does not rise with f over the fitted runs (slope " + std::to_string(b) + ")";
    return out;
  }
  out.f_threshold = f_bar + (std::sqrt(Q_th) - c) / b;
  out.f_zero = f_bar - c / b;
  // Delta method: var f_th = (var_c + (f_th - f_bar)^2 var_b)/b^2.
  const double lever = out.f_threshold - f_bar;
  // The normal quantile while the errors come from Q_err (the scatter does not exceed them);
  // Student's t of the fit's dof once they come from the residuals.
  const double quantile = chi2 > dof && dof > 0 ? t_quantile_95(dof) : t_quantile_95(0);
  const double half = quantile * std::sqrt(var_c + lever * lever * var_b) / b;
  out.f_low = out.f_threshold - half;
  out.f_high = out.f_threshold + half;
  if (!(out.f_threshold > 0.0) || !std::isfinite(half)) {
    out.reason =
        "the line through sqrt(Q) reaches Q_th at f = " + std::to_string(out.f_threshold) + ", not a positive force";
    return out;
  }
  out.ok = true;
  out.reason = "sqrt(Q) linear in f through " + std::to_string(out.points) +
               " settled runs with Q >= " + std::to_string(k_onset_min_Q_ratio) + " Q_th";
  return out;
}

std::vector<double> onset_probe_forces(const OnsetExtrapolation& fit, double f_low, double f_high, int probes_done,
                                       double rel_tol) {
  constexpr int k_max_probes = static_cast<int>(std::size(k_onset_probe_factors));
  std::vector<double> out;
  if (fit.points >= 2 || probes_done >= k_max_probes || !(f_low > 0.0) || !(f_high > f_low)) return out;
  if ((f_high - f_low) / f_high < 3.0 * rel_tol) return out;
  const double centre = std::sqrt(f_low * f_high);
  const int wanted = std::min(2 - fit.points, k_max_probes - probes_done);
  for (int k = probes_done; k < probes_done + wanted; ++k) {
    out.push_back(std::max(centre * k_onset_probe_factors[k], f_high * std::pow(k_onset_probe_above_f_high, k + 1)));
  }
  return out;
}

}  // namespace jamflow::analysis
