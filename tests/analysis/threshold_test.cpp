// threshold: Q_th = 1e-4 H^2 and the f_c bracket of the Q > Q_th rule.
#include <stdexcept>

#include <gtest/gtest.h>

#include "jamflow/analysis/analysis.hpp"

namespace ja = jamflow::analysis;

TEST(Threshold, FluxThresholdIsOneE4HSquared) {
  EXPECT_DOUBLE_EQ(ja::flux_threshold(400.0), 16.0);
  EXPECT_THROW(ja::flux_threshold(0.0), std::invalid_argument);
}

TEST(Threshold, CriticalForceBracketsTheCrossing) {
  const double H = 300.0;  // Q_th = 9
  std::vector<ja::FluxPoint> points{{3e-6, 20.0, 1.0}, {1e-6, 0.0, 0.0}, {2e-6, 8.9, 0.5}, {2.5e-6, 9.5, 0.5}};
  const auto c = ja::critical_force(H, points);
  EXPECT_EQ(c.state, "bracketed");
  EXPECT_DOUBLE_EQ(*c.crossing, 2.5e-6);
  EXPECT_DOUBLE_EQ(*c.below, 2e-6);
  EXPECT_DOUBLE_EQ(*c.above, 2.5e-6);
  EXPECT_DOUBLE_EQ(c.threshold, 9.0);
}

TEST(Threshold, CriticalForceStates) {
  EXPECT_EQ(ja::critical_force(100.0, {}).state, "empty");
  const auto below = ja::critical_force(100.0, {{1e-6, 0.0, 0.0}, {2e-6, 0.5, 0.0}});
  EXPECT_EQ(below.state, "all_below");
  EXPECT_FALSE(below.crossing);
  EXPECT_DOUBLE_EQ(*below.below, 2e-6);
  const auto above = ja::critical_force(100.0, {{1e-6, 5.0, 0.0}, {2e-6, 9.0, 0.0}});
  EXPECT_EQ(above.state, "all_above");
  EXPECT_DOUBLE_EQ(*above.crossing, 1e-6);
  EXPECT_FALSE(above.below);
}

TEST(Threshold, SameForceFromAnotherSeedDoesNotBracket) {
  const auto c = ja::critical_force(100.0, {{1e-6, 0.0, 0.0}, {2e-6, 0.1, 0.0}, {2e-6, 5.0, 0.0}});
  EXPECT_EQ(c.state, "bracketed");
  EXPECT_DOUBLE_EQ(*c.crossing, 2e-6);
  EXPECT_DOUBLE_EQ(*c.below, 1e-6);
}
