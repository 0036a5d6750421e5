// The threshold classifier and the drift measure on synthetic flux series: a settled flow well
// above or below Q_th is classified, a flow still decaying or rising towards Q_th is not, and
// a series too short or too noisy is left to the full steady rule.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "jamflow/stop_rules.hpp"

using jamflow::block_statistics;
using jamflow::classify_against_threshold;
using jamflow::ThresholdSide;

namespace {

// Q(t) = level(t) + Gaussian noise of standard deviation sigma, one sample per unit time.
template <class Level> std::vector<double> series(std::size_t samples, Level level, double sigma, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<double> out(samples);
  for (std::size_t k = 0; k < samples; ++k) out[k] = level(static_cast<double>(k + 1)) + noise(rng);
  return out;
}

// The classifier on the second half of the series, as the simulation uses it.
ThresholdSide classify(const std::vector<double>& q, double threshold) {
  const std::size_t begin = q.size() / 2;
  return classify_against_threshold(block_statistics(q, begin, q.size()), static_cast<double>(begin),
                                    static_cast<double>(q.size()), 1e5, threshold, 0.02);
}

}  // namespace

TEST(ThresholdClassifier, SettledFlowsAreClassifiedOnTheirSide) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    const auto above = series(
        2000, [](double) { return 1.5; }, 0.2, seed);
    EXPECT_EQ(classify(above, 1.0), ThresholdSide::above) << seed;
    const auto below = series(
        2000, [](double) { return 0.6; }, 0.2, seed);
    EXPECT_EQ(classify(below, 1.0), ThresholdSide::below) << seed;
    const auto jammed = series(
        2000, [](double) { return 0.0; }, 1e-4, seed);
    EXPECT_EQ(classify(jammed, 1.0), ThresholdSide::below) << seed;
  }
}

TEST(ThresholdClassifier, AFlowStillDecayingTowardsTheThresholdIsNotClassified) {
  // Q = 4 t^-0.2 crosses 1 at t = 1024: the window 200-400 lies above 1, but its drift fails
  // the steady rule's test, so the projection runs to max_time and crosses: undecided.
  const auto q = series(
      400, [](double t) { return 4.0 * std::pow(t, -0.2); }, 0.01, 3);
  EXPECT_GT(block_statistics(q, 200, 400).mean, 1.0);
  EXPECT_EQ(classify(q, 1.0), ThresholdSide::undecided);
  // The same flow decaying towards a level above the threshold is classified once flat.
  const auto flat = series(
      4000, [](double t) { return 1.3 + 3.0 * std::pow(t, -1.0); }, 0.05, 3);
  EXPECT_EQ(classify(flat, 1.0), ThresholdSide::above);
}

TEST(ThresholdClassifier, ASlowFlowStillSpeedingUpTowardsTheThresholdIsNotClassified) {
  // Q = 0.3 + 0.07 ln t: 0.82 in the window, 1 at t = 2.2e4 < max_time; its drift (3 % of the
  // mean per half-window) fails the steady rule's test, so the full run would go on past 1.
  const auto q = series(
      2000, [](double t) { return 0.3 + 0.07 * std::log(t); }, 0.01, 4);
  EXPECT_LT(block_statistics(q, 1000, 2000).mean, 1.0);
  EXPECT_EQ(classify(q, 1.0), ThresholdSide::undecided);
}

TEST(ThresholdClassifier, NoisyOrShortSeriesAreLeftToTheSteadyRule) {
  // 1.05 against 1 with noise 0.5: about 9 standard errors short of 4 sigma with 1000 samples.
  const auto noisy = series(
      2000, [](double) { return 1.05; }, 0.5, 5);
  EXPECT_EQ(classify(noisy, 1.0), ThresholdSide::undecided);
  const auto short_series = series(
      100, [](double) { return 5.0; }, 0.01, 5);  // window of 50 < 64 samples
  EXPECT_EQ(classify(short_series, 1.0), ThresholdSide::undecided);
}

TEST(ThresholdClassifier, FalseClassificationRateOnAFlatSeriesNearTheThresholdIsSmall) {
  // A flat Q = 1.1 with noise 0.5 against threshold 1 looked at every 16 samples up to 4000:
  // a wrong "below" answer needs a 4-sigma excursion; count them over 200 series.
  int wrong = 0, right = 0;
  for (unsigned seed = 0; seed < 200; ++seed) {
    const auto q = series(
        4000, [](double) { return 1.1; }, 0.5, 1000 + seed);
    for (std::size_t n = 128; n <= q.size(); n += 16) {
      const std::vector<double> head(q.begin(), q.begin() + static_cast<std::ptrdiff_t>(n));
      const auto side = classify(head, 1.0);
      if (side == ThresholdSide::below) ++wrong;
      if (side == ThresholdSide::above) ++right;
      if (side != ThresholdSide::undecided) break;
    }
  }
  EXPECT_LE(wrong, 2);    // at most 1 % of the series
  EXPECT_GE(right, 150);  // and most settle within 4000 samples
}

TEST(Drift, RelativeDriftIsTheChangeBetweenTheWindowHalves) {
  std::vector<double> q(64, 1.0);
  for (std::size_t k = 32; k < 64; ++k) q[k] = 1.2;
  const auto s = block_statistics(q, 0, q.size());
  EXPECT_NEAR(jamflow::relative_drift(s), 0.2 / 1.1, 1e-12);
  EXPECT_TRUE(jamflow::is_drifting(s, 0.02));
  std::vector<double> flat(64, 1.0);
  EXPECT_FALSE(jamflow::is_drifting(block_statistics(flat, 0, flat.size()), 0.02));
  EXPECT_TRUE(std::isnan(jamflow::relative_drift(block_statistics({}, 0, 0))));
}
