// pressure_fit on synthetic Pi(phi0) whose phi_c and B are known: the line, the slope at phi_c
// with its intervals, and the finite-size fit phi_c(H) = phi_c_inf - c/H.
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/analysis/analysis.hpp"
#include "paper_model.hpp"

namespace ja = jamflow::analysis;
using jamflow::analysis::test_model::k_B;
using jamflow::analysis::test_model::k_phi_c;

TEST(Pressure, FitRecoversBAndPhiC) {
  std::vector<ja::PressurePoint> points;
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 2e-5);
  for (double phi0 = 0.830; phi0 <= 0.8701; phi0 += 0.0025) {
    const double P = phi0 > k_phi_c ? k_B * (phi0 - k_phi_c) + noise(rng) : 1e-7;
    points.push_back({phi0, P, 0.0});
  }
  const auto fit = ja::fit_pressure(points);
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_NEAR(fit.B, k_B, 4 * fit.B_err + 1e-3);
  EXPECT_NEAR(fit.phi_c, k_phi_c, 4 * fit.phi_c_err + 1e-4);
  EXPECT_GT(fit.B_err, 0.0);
  EXPECT_GT(fit.phi_c_err, 0.0);
  EXPECT_LT(fit.phi_c_err, 1e-3);
  EXPECT_GT(fit.range_min, k_phi_c);  // only the jammed side enters
  EXPECT_NEAR(fit.range_max, 0.87, 1e-9);

  const auto rule = ja::threshold_phi_c(points);
  EXPECT_EQ(rule.state, "bracketed");
  EXPECT_NEAR(*rule.crossing, 0.845, 1e-9);  // first grid point above phi_c
  EXPECT_NEAR(*rule.below, 0.8425, 1e-9);
}

TEST(Pressure, ExactLineAndFitRange) {
  std::vector<ja::PressurePoint> points{{0.85, 0.4 * 0.007, 0}, {0.86, 0.4 * 0.017, 0}, {0.90, 0.1, 0}};
  ja::PressureFitOptions options;
  options.fit_max = 0.87;
  const auto fit = ja::fit_pressure(points, options);
  ASSERT_TRUE(fit.ok);
  EXPECT_EQ(fit.points_used, 2);
  EXPECT_NEAR(fit.B, 0.4, 1e-9);
  EXPECT_NEAR(fit.phi_c, 0.843, 1e-9);
  EXPECT_EQ(fit.B_err, 0.0);
}

TEST(Pressure, TooFewPointsIsNotOk) {
  const auto fit = ja::fit_pressure({{0.85, 0.003, 0}, {0.80, 0.0, 0}});
  EXPECT_FALSE(fit.ok);
  EXPECT_NE(fit.reason.find("at least 2"), std::string::npos);
}

// Pi = B x + C x^2 (x = phi0 - phi_c): exact data give B, C and phi_c back with no error; a
// level where one seed has not jammed stays out (the finite-size rounding); the line's phi_c
// sits high on convex data, which is why the quadratic is the rule.
TEST(Pressure, QuadraticFitIsTheSlopeAtPhiC) {
  constexpr double k_C = 2.0, k_true_phi_c = 0.832;
  std::vector<ja::PressurePoint> points;
  for (double phi0 : {0.80, 0.82, 0.835, 0.84, 0.85, 0.86, 0.87, 0.88}) {
    const double x = phi0 - k_true_phi_c;
    for (int seed = 0; seed < 3; ++seed) points.push_back({phi0, x > 0 ? k_B * x + k_C * x * x : 1e-8, 0.0});
  }
  points.push_back({0.83, 1e-4, 0.0});  // one seed of phi0 = 0.83 jammed, two not: the level stays out
  points.push_back({0.83, 1e-8, 0.0});
  points.push_back({0.83, 1e-8, 0.0});
  const auto fit = ja::fit_pressure(points);
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_EQ(fit.model, "quadratic");
  EXPECT_EQ(fit.levels_used, 6);
  EXPECT_EQ(fit.points_used, 18);
  EXPECT_NEAR(fit.range_min, 0.835, 1e-12);
  EXPECT_NEAR(fit.B, k_B, 1e-9);
  EXPECT_NEAR(fit.C, k_C, 1e-7);
  EXPECT_NEAR(fit.phi_c, k_true_phi_c, 1e-10);
  EXPECT_LT(fit.phi_c_err, 1e-9);
  EXPECT_LE(fit.phi_c_low, fit.phi_c);
  EXPECT_GE(fit.phi_c_high, fit.phi_c);

  // A straight line through the same levels: a steeper B and a phi_c above the truth.
  const auto line =
      ja::fit_pressure({{0.85, k_B * 0.018 + k_C * 0.018 * 0.018, 0}, {0.88, k_B * 0.048 + k_C * 0.048 * 0.048, 0}});
  ASSERT_TRUE(line.ok);
  EXPECT_EQ(line.model, "line");
  EXPECT_FALSE(line.model_reason.empty());
  EXPECT_GT(line.B, k_B + 0.1);
  EXPECT_GT(line.phi_c, k_true_phi_c + 0.003);
}

// A quadratic without a root of positive slope (here a convex curve whose minimum lies above
// P_th, as channels of several H pooled can give) falls back to the line, and says so.
TEST(Pressure, QuadraticWithoutARootFallsBackToTheLine) {
  std::vector<ja::PressurePoint> points;
  for (double phi0 : {0.84, 0.85, 0.86, 0.87, 0.88})
    points.push_back({phi0, 1e-3 + 5.0 * (phi0 - 0.845) * (phi0 - 0.845), 0});
  const auto fit = ja::fit_pressure(points);
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_EQ(fit.model, "line");
  EXPECT_NE(fit.model_reason.find("no root with a positive slope"), std::string::npos) << fit.model_reason;
  EXPECT_EQ(fit.C, 0.0);
  EXPECT_EQ(fit.dof, 3);
  EXPECT_GT(fit.B, 0.0);
  EXPECT_LT(fit.phi_c_low, fit.phi_c);
  EXPECT_GT(fit.phi_c_high, fit.phi_c);
}

// The intervals hold the truth at their stated 95 % over many noisy sweeps: 8 levels x 3 seeds
// of Pi = 0.4 x + 2 x^2 with normal noise of 2e-4 (about the seed scatter of L = 50 static
// runs near phi_c); phi_c by Fieller's interval, B by the delta method's.
TEST(Pressure, QuadraticFitIntervalsHoldTheTruth) {
  constexpr double k_C = 2.0, k_true_phi_c = 0.832, k_sigma = 2e-4;
  std::mt19937 rng(31);
  std::normal_distribution<double> noise(0.0, k_sigma);
  const int draws = 2000;
  int phi_c_held = 0, B_held = 0, bounded = 0;
  double width = 0.0;
  for (int k = 0; k < draws; ++k) {
    std::vector<ja::PressurePoint> points;
    for (double phi0 : {0.836, 0.84, 0.845, 0.85, 0.855, 0.86, 0.87, 0.88}) {
      const double x = phi0 - k_true_phi_c;
      for (int seed = 0; seed < 3; ++seed) points.push_back({phi0, k_B * x + k_C * x * x + noise(rng), 0.0});
    }
    const auto fit = ja::fit_pressure(points);
    ASSERT_TRUE(fit.ok) << fit.reason;
    ASSERT_EQ(fit.model, "quadratic");
    ASSERT_EQ(fit.dof, 21);
    if (fit.phi_c_low <= k_true_phi_c && k_true_phi_c <= fit.phi_c_high) ++phi_c_held;
    if (fit.B_low <= k_B && k_B <= fit.B_high) ++B_held;
    if (fit.phi_c_interval_bounded) ++bounded;
    width += (fit.phi_c_high - fit.phi_c_low) / draws;
  }
  // 95 % of 2000: 1900, binomial standard deviation 9.7.
  EXPECT_GT(phi_c_held, 1870);
  EXPECT_LT(phi_c_held, 1930);
  EXPECT_GT(B_held, 1850);
  EXPECT_LT(B_held, 1950);
  EXPECT_EQ(bounded, draws);
  EXPECT_GT(width, 1e-4);
  EXPECT_LT(width, 3e-3);
  std::printf("phi_c held %d, B held %d of %d; mean phi_c interval width %.5f\n", phi_c_held, B_held, draws, width);
}

// phi_c(H) = phi_c_inf - c/H by weighted least squares: exact on the line, and on noisy
// channels drawn with their stated errors the interval holds the true phi_c_inf about 95 % of
// the time (coverage measured over 2000 draws), with the errors taken as known.
TEST(Pressure, FiniteSizeFitRecoversTheInfiniteChannel) {
  constexpr double k_c = 0.83;
  const std::vector<double> Hs{25, 50, 100};
  std::vector<ja::ChannelPhiC> exact;
  exact.reserve(Hs.size());
  for (double H : Hs) exact.push_back({H, k_phi_c - k_c / H, 1e-3});
  const auto line = ja::fit_finite_size(exact);
  ASSERT_TRUE(line.ok) << line.reason;
  EXPECT_NEAR(line.phi_c_inf, k_phi_c, 1e-12);
  EXPECT_NEAR(line.c, k_c, 1e-9);
  EXPECT_NEAR(line.chi2, 0.0, 1e-12);
  EXPECT_EQ(line.dof, 1);
  EXPECT_EQ(line.scale, 1.0);
  // Known errors: sigma(phi_c_inf)^2 = [(X^T W X)^-1]_00, by hand for x = 1/H, w = 1e6.
  double Sw = 0, Sx = 0, Sxx = 0;
  for (double H : Hs) {
    Sw += 1e6;
    Sx += 1e6 / H;
    Sxx += 1e6 / (H * H);
  }
  EXPECT_NEAR(line.phi_c_inf_err, std::sqrt(Sxx / (Sw * Sxx - Sx * Sx)), 1e-12);
  EXPECT_NEAR(line.interval95_high - line.interval95_low, 2 * 1.96 * line.phi_c_inf_err, 1e-12);

  std::mt19937 rng(11);
  int covered = 0;
  const int draws = 2000;
  for (int k = 0; k < draws; ++k) {
    std::vector<ja::ChannelPhiC> noisy;
    for (double H : {20.0, 25.0, 50.0, 100.0, 200.0}) {
      const double sigma = 2e-3 * std::sqrt(25.0 / H);
      std::normal_distribution<double> noise(0.0, sigma);
      noisy.push_back({H, k_phi_c - k_c / H + noise(rng), sigma});
    }
    const auto fit = ja::fit_finite_size(noisy);
    ASSERT_TRUE(fit.ok);
    // scale >= 1 only widens the interval: coverage at or above the nominal 95 %.
    if (fit.interval95_low <= k_phi_c && k_phi_c <= fit.interval95_high) ++covered;
  }
  EXPECT_GT(covered, 0.94 * draws);
  EXPECT_LT(covered, 0.995 * draws);

  // Points farther apart than their errors allow: the covariance is scaled by chi2/dof.
  const auto scattered = ja::fit_finite_size({{25, 0.80, 1e-4}, {50, 0.83, 1e-4}, {100, 0.83, 1e-4}});
  ASSERT_TRUE(scattered.ok);
  EXPECT_GT(scattered.scale, 1.0);
  EXPECT_NEAR(scattered.scale, scattered.chi2 / scattered.dof, 1e-12);

  EXPECT_FALSE(ja::fit_finite_size({{25, 0.81, 1e-3}}).ok);
  EXPECT_FALSE(ja::fit_finite_size({{25, 0.81, 1e-3}, {25, 0.82, 1e-3}}).ok);
  const auto unweighted = ja::fit_finite_size({{25, 0.81, 0.0}, {50, 0.82, 1e-3}});
  EXPECT_FALSE(unweighted.ok);
  EXPECT_NE(unweighted.reason.find("no positive phi_c error"), std::string::npos);
}
