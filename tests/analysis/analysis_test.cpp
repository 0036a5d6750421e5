// Unit tests of the analysis on synthetic data whose phi_c, B, f_c and collapse are known.
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <tuple>

#include <gtest/gtest.h>

#include "jamflow/analysis/analysis.hpp"

namespace ja = jamflow::analysis;

namespace {

// The paper's model with round numbers: Pi = B (phi0 - phi_c), f_c = 2 mu_s Pi/(rho_s phi0 H),
// and Q = H^2 sqrt(dphi) alpha (beta x - 1)^2 above f_c with x = f H/dphi, beta = 1/x_c.
constexpr double k_B = 0.4, k_phi_c = 0.843, k_mu_s = 0.1;

double model_fc(double phi0, double H) { return ja::continuum_fc(k_mu_s, k_B * (phi0 - k_phi_c), phi0, H); }

double model_Q(double phi0, double H, double f) {
  const double dphi = phi0 - k_phi_c;
  const double fc = model_fc(phi0, H);
  if (f <= fc) return 0.0;
  const double xc = fc * H / dphi;
  const double beta = 1.0 / xc, alpha = 0.05;
  const double x = f * H / dphi;
  return H * H * std::sqrt(dphi) * alpha * (beta * x - 1.0) * (beta * x - 1.0);
}

}  // namespace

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

TEST(Collapse, QualityIsZeroForPerfectPowerLawsAndGrowsWithScatter) {
  std::vector<ja::Series> good, bad;
  for (int s = 0; s < 3; ++s) {
    ja::Series g, b;
    for (int i = 0; i < 10; ++i) {
      const double x = std::pow(10.0, 0.1 * i + 0.05 * s);
      g.points.push_back({x, 3.0 * x * x});
      b.points.push_back({x, 3.0 * x * x * (1.0 + 0.2 * s)});
    }
    good.push_back(g);
    bad.push_back(b);
  }
  const auto q_good = ja::collapse_quality(good);
  ASSERT_TRUE(q_good.rms_log_scatter);
  EXPECT_NEAR(*q_good.rms_log_scatter, 0.0, 1e-12);
  EXPECT_GT(q_good.comparisons, 10);
  const auto q_bad = ja::collapse_quality(bad);
  EXPECT_GT(*q_bad.rms_log_scatter, 0.1);
  EXPECT_FALSE(ja::collapse_quality({good[0]}).rms_log_scatter);
}

TEST(Collapse, FcCollapseRecoversSlopeAndMuS) {
  std::vector<ja::FcInput> inputs;
  for (double H : {200.0, 300.0, 400.0}) {
    for (double phi0 : {0.845, 0.85, 0.86, 0.87}) {
      inputs.push_back({phi0, H, model_fc(phi0, H), k_B * (phi0 - k_phi_c)});
    }
  }
  const auto c = ja::fc_collapse(inputs, k_phi_c, k_B);
  ASSERT_EQ(c.rows.size(), 12u);
  EXPECT_DOUBLE_EQ(c.rows.front().H, 200.0);
  // f_c H = 2 mu_s B dphi/(rho_s phi0): the slope is 2 mu_s B/(rho_s phi0) to within phi0's spread.
  const double slope = 2.0 * k_mu_s * k_B / (ja::k_rho_s * 0.855);
  EXPECT_NEAR(*c.slope, slope, 0.02 * slope);
  EXPECT_LT(*c.slope_rms_log, 0.02);
  ASSERT_TRUE(c.quality.rms_log_scatter);
  EXPECT_LT(*c.quality.rms_log_scatter, 1e-9);  // f_c H does not depend on H at all
  EXPECT_NEAR(*c.mu_s_mean, k_mu_s, 1e-12);
  EXPECT_NEAR(*c.mu_s_std, 0.0, 1e-12);
  // F uses phi_c where the data have phi0: mu_s from the slope is off by O(dphi/phi_c).
  EXPECT_NEAR(*c.mu_s_from_slope, k_mu_s, 0.05 * k_mu_s);
}

// A finite-size shift: each H jams at its own phi_c(H). Scaled with one phi_c the f_c curves of
// different H separate; scaled with each H's own they fall on one line again.
TEST(Collapse, PerHPhiCUndoesAFiniteSizeShift) {
  const std::map<double, double> phi_c_of_H = {{25.0, 0.80}, {50.0, 0.82}, {100.0, 0.83}};
  std::vector<ja::FcInput> inputs;
  for (const auto& [H, phi_c] : phi_c_of_H) {
    for (double dphi : {0.01, 0.02, 0.03, 0.04}) {
      const double phi0 = phi_c + dphi;
      // Eq:fc with Pi = B (phi0 - phi_c(H)).
      inputs.push_back({phi0, H, 2.0 * k_mu_s * k_B * dphi / (ja::k_rho_s * phi0 * H), k_B * dphi});
    }
  }
  const auto common = ja::fc_collapse(inputs, 0.81, k_B);
  const auto per_H = ja::fc_collapse(inputs, ja::CriticalFraction(0.81, phi_c_of_H), k_B);
  ASSERT_TRUE(common.quality.rms_log_scatter && per_H.quality.rms_log_scatter);
  EXPECT_GT(*common.quality.rms_log_scatter, 0.3);
  EXPECT_LT(*per_H.quality.rms_log_scatter, 0.05);  // what is left: phi0 in the denominator of Eq:fc
  for (const auto& row : per_H.rows) EXPECT_NEAR(row.dphi, row.phi0 - phi_c_of_H.at(row.H), 1e-15);
  EXPECT_DOUBLE_EQ(ja::CriticalFraction(0.81, phi_c_of_H).at(75.0), 0.81);  // an H without its own

  std::vector<ja::FluxSeriesInput> flux;
  flux.reserve(phi_c_of_H.size());
  for (const auto& [H, phi_c] : phi_c_of_H) flux.push_back({phi_c + 0.005, H, {{1e-3, 10.0, 0.0}}, std::nullopt});
  const auto scaled = ja::flux_collapse(flux, ja::CriticalFraction(0.81, phi_c_of_H));
  ASSERT_EQ(scaled.rows.size(), 3u);  // with 0.81 for all, phi0 = 0.805 (H = 25) would be dropped
  for (const auto& row : scaled.rows) EXPECT_NEAR(row.x, row.f * row.H / 0.005, 1e-9);
}

TEST(Collapse, FluxCollapseRecoversAlphaBeta) {
  std::vector<ja::FluxSeriesInput> inputs;
  for (double H : {300.0, 400.0}) {
    for (double phi0 : {0.85, 0.86}) {
      ja::FluxSeriesInput in{phi0, H, {}, model_fc(phi0, H)};
      for (double ratio = 0.8; ratio <= 2.01; ratio += 0.1) {
        const double f = ratio * *in.f_c;
        in.points.push_back({f, model_Q(phi0, H, f), 0.0});
      }
      inputs.push_back(in);
    }
  }
  const auto c = ja::flux_collapse(inputs, k_phi_c, 1.0);
  EXPECT_FALSE(c.rows.empty());
  ASSERT_TRUE(c.onset.ok) << c.onset.reason;
  // x_c = f_c H/dphi = 2 mu_s B/(rho_s phi0) differs slightly between phi0: beta ~ 1/x_c.
  const double beta = ja::k_rho_s * 0.855 / (2.0 * k_mu_s * k_B);
  EXPECT_NEAR(c.onset.beta, beta, 0.03 * beta);
  EXPECT_NEAR(c.onset.alpha, 0.05, 0.01);
  // Same phi0, different H collapse exactly; different phi0 only to within 1/phi0.
  ASSERT_TRUE(c.quality.rms_log_scatter);
  EXPECT_LT(*c.quality.rms_log_scatter, 0.2);
  EXPECT_GT(c.quality.comparisons, 0);
}

TEST(Collapse, FluxCollapseSkipsUnjammableSeries) {
  const auto c = ja::flux_collapse({{0.84, 300.0, {{1e-5, 100.0, 0.0}}, std::nullopt}}, k_phi_c);
  EXPECT_TRUE(c.rows.empty());
  EXPECT_FALSE(c.onset.ok);
}
