// Block-averaging statistics for the steady-state rule.
#include "jamflow/stop_rules.hpp"

#include <cmath>

namespace jamflow {

SeriesStatistics block_statistics(const std::vector<double>& series, std::size_t begin, std::size_t end,
                                  std::size_t blocks) {
  SeriesStatistics out;
  if (end <= begin) return out;
  const std::size_t count = end - begin;
  out.samples = count;
  if (count < blocks) blocks = count;
  const std::size_t block_length = count / blocks;
  // The first (count mod blocks) samples are left out so all blocks have the same length.
  const std::size_t start = end - blocks * block_length;
  std::vector<double> means(blocks, 0.0);
  for (std::size_t b = 0; b < blocks; ++b) {
    double sum = 0.0;
    for (std::size_t k = 0; k < block_length; ++k) sum += series[start + b * block_length + k];
    means[b] = sum / static_cast<double>(block_length);
  }
  auto mean_and_error = [&](std::size_t from, std::size_t to, double& mean, double& error) {
    const auto n = static_cast<double>(to - from);
    double sum = 0.0;
    for (std::size_t b = from; b < to; ++b) sum += means[b];
    mean = sum / n;
    double var = 0.0;
    for (std::size_t b = from; b < to; ++b) var += (means[b] - mean) * (means[b] - mean);
    error = n > 1 ? std::sqrt(var / (n - 1) / n) : 0.0;
  };
  mean_and_error(0, blocks, out.mean, out.standard_error);
  double error_first = 0.0, error_second = 0.0;
  mean_and_error(0, blocks / 2, out.first_half_mean, error_first);
  mean_and_error(blocks / 2, blocks, out.second_half_mean, error_second);
  out.drift_error = std::sqrt(error_first * error_first + error_second * error_second);
  return out;
}

bool is_steady(const SeriesStatistics& s, double rel_tol) {
  if (s.samples < 64 || !(std::abs(s.mean) > 0.0)) return false;
  const double drift = std::abs(s.second_half_mean - s.first_half_mean);
  const bool no_drift = drift <= 2.5 * s.drift_error || drift <= rel_tol * std::abs(s.mean);
  return no_drift && s.standard_error <= rel_tol * std::abs(s.mean);
}

}  // namespace jamflow
