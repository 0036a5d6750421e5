// Block-averaging statistics for the steady-state rule.
#include "jamflow/stop_rules.hpp"

#include <algorithm>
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

namespace {
constexpr std::size_t k_min_window_samples = 64;
}  // namespace

bool is_drifting(const SeriesStatistics& s, double rel_tol) {
  const double drift = std::abs(s.second_half_mean - s.first_half_mean);
  return !(drift <= 2.5 * s.drift_error || drift <= rel_tol * std::abs(s.mean));
}

bool is_steady(const SeriesStatistics& s, double rel_tol) {
  if (s.samples < k_min_window_samples || !(std::abs(s.mean) > 0.0)) return false;
  return !is_drifting(s, rel_tol) && s.standard_error <= rel_tol * std::abs(s.mean);
}

double relative_drift(const SeriesStatistics& s) {
  if (s.samples == 0 || !(std::abs(s.mean) > 0.0)) return std::nan("");
  return (s.second_half_mean - s.first_half_mean) / std::abs(s.mean);
}

const char* threshold_side_name(ThresholdSide side) {
  switch (side) {
    case ThresholdSide::undecided: return "undecided";
    case ThresholdSide::above: return "above";
    case ThresholdSide::below: return "below";
  }
  return "unknown";
}

ThresholdSide classify_against_threshold(const SeriesStatistics& w, double window_start, double window_end,
                                         double max_time, double threshold, double rel_tol) {
  if (w.samples < k_min_window_samples || !(window_end > window_start) || !(window_start >= 0.0)) {
    return ThresholdSide::undecided;
  }
  if (!std::isfinite(w.mean) || !std::isfinite(w.standard_error)) return ThresholdSide::undecided;
  const bool above = w.mean > threshold;
  // 1. separation of the window mean from the threshold.
  if (!(std::abs(w.mean - threshold) >= k_classify_sigmas * w.standard_error)) return ThresholdSide::undecided;
  // 2. both halves on the mean's side.
  if (above != (w.first_half_mean > threshold) || above != (w.second_half_mean > threshold)) {
    return ThresholdSide::undecided;
  }
  // 3. the trend, moved towards the threshold by k_classify_trend_sigmas of its error, projected
  // to the horizon: the steady rule's own drift test says how far away that is. A trend it
  // would accept stops the full run soon (k_classify_horizon_factor x the window's end); a
  // trend it refuses keeps the full run going, possibly to max_time.
  const double span = window_end - window_start;
  const double t1 = window_start + 0.25 * span, t2 = window_start + 0.75 * span;
  const double trend = w.second_half_mean - w.first_half_mean;
  const double h1 = w.first_half_mean;
  const double adverse = above ? std::min(trend - k_classify_trend_sigmas * w.drift_error, 0.0)
                               : std::max(trend + k_classify_trend_sigmas * w.drift_error, 0.0);
  const double late = h1 + adverse;
  const double horizon =
      is_drifting(w, rel_tol) ? max_time : std::min(max_time, k_classify_horizon_factor * window_end);
  const double far = std::max(horizon, t2);
  double projected = late;
  if (above) {
    // A flow above Q_th relaxing towards it: Q ~ t^-a through the two half-means (log-log).
    if (!(late > threshold)) return ThresholdSide::undecided;
    const double exponent = std::log(h1 / late) / std::log(t2 / t1);
    projected = late * std::pow(far / t2, -exponent);
  } else {
    // A slow flow below Q_th speeding up towards it (or a jammed packing's noise about zero):
    // linear in ln t, which a power law from zero would overshoot without bound.
    if (!(late < threshold)) return ThresholdSide::undecided;
    projected = late + adverse * std::log(far / t2) / std::log(t2 / t1);
  }
  if (!std::isfinite(projected)) return ThresholdSide::undecided;
  if (above) return projected > threshold ? ThresholdSide::above : ThresholdSide::undecided;
  return projected < threshold ? ThresholdSide::below : ThresholdSide::undecided;
}

}  // namespace jamflow
