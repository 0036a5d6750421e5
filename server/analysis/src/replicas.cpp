// The flowing fraction of a bracket end's replicas and its Wilson score interval.
#include "jamflow/analysis/replicas.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace jamflow::analysis {

FlowingFraction flowing_fraction(int flowing, int runs) {
  if (runs < 0 || flowing < 0 || flowing > runs) {
    throw std::invalid_argument("flowing_fraction: need 0 <= flowing <= runs, got " + std::to_string(flowing) + " of " +
                                std::to_string(runs));
  }
  FlowingFraction out;
  out.runs = runs;
  out.flowing = flowing;
  if (runs == 0) return out;
  constexpr double z = 1.96;  // two-sided 95 %
  const double n = runs;
  const double p = flowing / n;
  const double centre = p + z * z / (2.0 * n);
  const double half = z * std::sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n));
  const double scale = 1.0 + z * z / n;
  out.fraction = p;
  out.low = std::max(0.0, (centre - half) / scale);
  out.high = std::min(1.0, (centre + half) / scale);
  return out;
}

}  // namespace jamflow::analysis
