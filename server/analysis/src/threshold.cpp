// Threshold crossings: the paper's rule for f_c (flux) and for phi_c (pressure).
#include <algorithm>
#include <stdexcept>

#include "jamflow/analysis/threshold.hpp"

namespace jamflow::analysis {

double flux_threshold(double H) {
  if (!(H > 0.0)) throw std::invalid_argument("H must be > 0");
  return k_flux_threshold_coefficient * H * H;
}

Crossing threshold_crossing(std::vector<CurvePoint> points, double threshold) {
  Crossing out;
  out.threshold = threshold;
  if (points.empty()) return out;
  std::sort(points.begin(), points.end(), [](const CurvePoint& a, const CurvePoint& b) { return a.x < b.x; });
  auto first_above = std::find_if(points.begin(), points.end(), [&](const CurvePoint& p) { return p.y > threshold; });
  if (first_above == points.end()) {
    out.state = "all_below";
    out.below = points.back().x;
    return out;
  }
  out.crossing = first_above->x;
  out.above = first_above->x;
  // Points left of the crossing are all at or below the threshold by construction; a point at
  // the same x (another seed) does not bracket it.
  auto last_below = first_above;
  while (last_below != points.begin() && std::prev(last_below)->x >= out.crossing.value()) --last_below;
  if (last_below == points.begin()) {
    out.state = "all_above";
  } else {
    out.state = "bracketed";
    out.below = std::prev(last_below)->x;
  }
  return out;
}

Crossing critical_force(double H, const std::vector<FluxPoint>& points) {
  std::vector<CurvePoint> curve;
  curve.reserve(points.size());
  for (const auto& p : points) curve.push_back({p.f, p.Q});
  return threshold_crossing(std::move(curve), flux_threshold(H));
}

}  // namespace jamflow::analysis
