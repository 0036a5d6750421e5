// The logistic fit of P(flow | f) and f_50's profile-likelihood interval.
#include "jamflow/analysis/flowing_logistic.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace jamflow::analysis {
namespace {

// log(1 / (1 + exp(-z))), without overflow for either sign of z.
double log_sigmoid(double z) { return z >= 0.0 ? -std::log1p(std::exp(-z)) : z - std::log1p(std::exp(z)); }

constexpr double k_profile_drop = 1.920729410347062;  // chi^2_1(0.95) / 2
constexpr double k_range_pad = 0.3;                   // ln f searched beyond the outermost runs
constexpr int k_centre_points = 401;
constexpr int k_width_points = 61;

struct Point {
  double x;  // ln f
  bool flows;
};

double log_likelihood(const std::vector<Point>& points, double centre, double width) {
  double total = 0.0;
  for (const auto& p : points) {
    const double z = (p.x - centre) / width;
    total += log_sigmoid(p.flows ? z : -z);
  }
  return total;
}

// The profile log-likelihood max_w log L(centre, w) on k_centre_points centres over [x_lo, x_hi]:
// its maximum (the middle of a plateau of equal best values: separable runs are flat across
// their gap at the width floor), the width there, and the interval where it is within
// k_profile_drop of the maximum, each end interpolated linearly to the crossing; bounded false
// when the interval reaches an end of the scan.
struct ProfileScan {
  double centre = 0.0, width = 0.0, low = 0.0, high = 0.0;
  bool bounded = true;
};

ProfileScan scan_profile(const std::vector<Point>& points, double x_lo, double x_hi, double width_min) {
  std::vector<double> profile(k_centre_points), best_width(k_centre_points);
  const double log_w_min = std::log(width_min), log_w_max = std::log(k_logistic_width_max);
  const auto centre_of = [&](double i) { return x_lo + (x_hi - x_lo) * i / (k_centre_points - 1); };
  for (int i = 0; i < k_centre_points; ++i) {
    profile[i] = -std::numeric_limits<double>::infinity();
    for (int j = 0; j < k_width_points; ++j) {
      const double width = std::exp(log_w_min + (log_w_max - log_w_min) * j / (k_width_points - 1));
      const double value = log_likelihood(points, centre_of(i), width);
      if (value > profile[i]) {
        profile[i] = value;
        best_width[i] = width;
      }
    }
  }
  const double best = *std::max_element(profile.begin(), profile.end());
  int first_best = -1, last_best = -1;
  for (int i = 0; i < k_centre_points; ++i) {
    if (profile[i] >= best - 1e-9 * std::max(1.0, std::abs(best))) {
      if (first_best < 0) first_best = i;
      last_best = i;
    }
  }
  ProfileScan out;
  out.centre = centre_of(0.5 * (first_best + last_best));
  out.width = best_width[(first_best + last_best) / 2];
  const double cut = best - k_profile_drop;
  int lo = first_best, hi = last_best;
  for (int i = 0; i < k_centre_points; ++i) {
    if (profile[i] >= cut) {
      lo = std::min(lo, i);
      hi = std::max(hi, i);
    }
  }
  const auto crossing = [&](int inside, int outside) {
    const double a = profile[inside], b = profile[outside];
    const double t = a > b ? (a - cut) / (a - b) : 0.0;
    return centre_of(inside + t * (outside - inside));
  };
  out.bounded = lo > 0 && hi < k_centre_points - 1;
  out.low = lo > 0 ? crossing(lo, lo - 1) : centre_of(0);
  out.high = hi < k_centre_points - 1 ? crossing(hi, hi + 1) : centre_of(k_centre_points - 1);
  return out;
}

}  // namespace

FlowingLogisticFit fit_flowing_logistic(const std::vector<SideSample>& samples) {
  FlowingLogisticFit out;
  std::vector<Point> points;
  points.reserve(samples.size());
  for (const auto& s : samples) {
    if (!std::isfinite(s.f) || !(s.f > 0.0)) {
      throw std::invalid_argument("fit_flowing_logistic: every force must be finite and > 0, got " +
                                  std::to_string(s.f));
    }
    points.push_back({std::log(s.f), s.flows});
    ++out.runs;
    if (s.flows) ++out.flowing;
  }
  if (out.runs == 0) {
    out.reason = "no answered run";
    return out;
  }
  if (out.flowing == 0 || out.flowing == out.runs) {
    out.reason =
        "every run " + std::string(out.flowing == 0 ? "stays below" : "flows above") + " Q_th: no crossing to fit";
    return out;
  }
  const auto [lowest, highest] =
      std::minmax_element(points.begin(), points.end(), [](const Point& a, const Point& b) { return a.x < b.x; });
  const double x_min = lowest->x - k_range_pad, x_max = highest->x + k_range_pad;
  // Separable runs (every run below at a lower f than every run that flows) fit best at the
  // width floor, which must stay well under their gap, or the fit leans to the side with more
  // runs near it and f_50 leaves the gap: the floor is a tenth of the gap when that is under 1e-3.
  double highest_below = -std::numeric_limits<double>::infinity();
  double lowest_flowing = std::numeric_limits<double>::infinity();
  for (const auto& p : points) {
    if (p.flows) {
      lowest_flowing = std::min(lowest_flowing, p.x);
    } else {
      highest_below = std::max(highest_below, p.x);
    }
  }
  const double gap = lowest_flowing - highest_below;
  const double width_min = gap > 0.0 ? std::min(k_logistic_width_min, 0.1 * gap) : k_logistic_width_min;
  // A coarse scan over the whole range finds the interval; a fine one over it (one coarse step
  // wider each side) places f_50 and the ends to a 400th of the interval, so that f_50 stays
  // inside a bracket narrower than the coarse step (rel_tol down to 1e-4).
  const ProfileScan coarse = scan_profile(points, x_min, x_max, width_min);
  const double step = (x_max - x_min) / (k_centre_points - 1);
  const ProfileScan fine =
      scan_profile(points, std::max(x_min, coarse.low - step), std::min(x_max, coarse.high + step), width_min);
  out.f_50 = std::exp(fine.centre);
  out.width = fine.width;
  out.f_low = std::exp(fine.low);
  out.f_high = std::exp(fine.high);
  out.bounded = coarse.bounded;
  out.ok = true;
  if (!out.bounded) out.reason = "the runs do not bound f_50: the interval reaches the range searched";
  if (out.width >= k_logistic_width_max * (1.0 - 1e-9)) {
    out.reason += std::string(out.reason.empty() ? "" : "; ") +
                  "w is at its ceiling: the runs' sides barely follow f (or flow below where they arrest)";
  }
  return out;
}

}  // namespace jamflow::analysis
