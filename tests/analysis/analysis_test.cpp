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
  const auto line = ja::fit_pressure({{0.85, k_B * 0.018 + k_C * 0.018 * 0.018, 0}, {0.88, k_B * 0.048 + k_C * 0.048 * 0.048, 0}});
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
  for (double phi0 : {0.84, 0.85, 0.86, 0.87, 0.88}) points.push_back({phi0, 1e-3 + 5.0 * (phi0 - 0.845) * (phi0 - 0.845), 0});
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

TEST(FcSearch, ConvergesOnSyntheticModel) {
  const double phi0 = 0.85, H = 400.0;
  const double true_fc = model_fc(phi0, H);
  ja::FcSearchOptions options;
  options.rel_tol = 0.02;
  // A continuum estimate off by 30 %.
  const double estimate = 1.3 * true_fc;
  std::vector<ja::FluxPoint> points;
  ja::FcSearchStep step;
  for (int round = 0; round < 50; ++round) {
    step = ja::fc_search_step(options, H, estimate, points);
    if (step.state != "run") break;
    for (double f : step.next_f)
      points.push_back({f, model_Q(phi0, H, f) > ja::flux_threshold(H) ? model_Q(phi0, H, f) : 0.0, 0.0});
  }
  ASSERT_EQ(step.state, "converged") << step.reason;
  EXPECT_LT((*step.f_high - *step.f_low) / *step.f_c, options.rel_tol);
  // The paper's rule finds where Q crosses Q_th, which in this model is above the onset at
  // true_fc: Q = Q_th at eps = sqrt(Q_th/(H^2 sqrt(dphi) alpha)).
  const double eps_th = std::sqrt(ja::flux_threshold(H) / (H * H * std::sqrt(phi0 - k_phi_c) * 0.05));
  const double f_th = true_fc * (1.0 + eps_th);
  EXPECT_LT(*step.f_low, f_th);
  EXPECT_GE(*step.f_high, f_th);
  EXPECT_LT(static_cast<std::int64_t>(points.size()), ja::uniform_grid_jobs(options));
}

TEST(FcSearch, OnlyTheRoundThatClosesTheBracketIsFinal) {
  // final_round marks the forces whose "above" closes the bracket: in a bisection exactly the
  // last round (whatever its runs answer, the bracket then meets rel_tol), and no round before it.
  const double phi0 = 0.85, H = 400.0;
  ja::FcSearchOptions options;
  options.rel_tol = 0.02;
  for (int forces : {1, 2}) {
    std::vector<ja::FluxPoint> points;
    std::vector<bool> finals;
    ja::FcSearchStep step;
    for (int round = 0; round < 50; ++round) {
      step = ja::fc_search_step(options, H, 1.3 * model_fc(phi0, H), points, forces);
      if (step.state != "run") break;
      finals.push_back(step.final_round);
      for (double f : step.next_f) {
        points.push_back({f, model_Q(phi0, H, f) > ja::flux_threshold(H) ? model_Q(phi0, H, f) : 0.0, 0.0});
      }
    }
    ASSERT_EQ(step.state, "converged") << forces;
    ASSERT_GE(finals.size(), 3u);
    EXPECT_TRUE(finals.back()) << forces;
    for (std::size_t k = 0; k + 1 < finals.size(); ++k) EXPECT_FALSE(finals[k]) << forces << " round " << k;
  }
  // A bracket 3 % wide at rel_tol 0.02: its midpoint leaves halves of 1.5 %, both converged.
  EXPECT_TRUE(ja::fc_search_step(options, H, 1e-5, {{1e-5, 0.0, 0.0}, {1.03e-5, 1000.0, 0.0}}).final_round);
  // 5 % wide: halves of 2.5 %, not yet.
  EXPECT_FALSE(ja::fc_search_step(options, H, 1e-5, {{1e-5, 0.0, 0.0}, {1.05e-5, 1000.0, 0.0}}).final_round);
}

namespace {

// A one-force search from a continuum estimate `estimate_error` x model_fc on the flux Q(f):
// every round's force, in order, and the last step.
template <class Flux>
ja::FcSearchStep search_flux(ja::FcPlacement placement, double phi0, double H, double estimate_error, Flux flux,
                             std::vector<double>& forces) {
  ja::FcSearchOptions options;
  options.placement = placement;
  std::vector<ja::FluxPoint> points;
  ja::FcSearchStep step;
  for (int round = 0; round < 50; ++round) {
    step = ja::fc_search_step(options, H, estimate_error * model_fc(phi0, H), points);
    if (step.state != "run") break;
    for (double f : step.next_f) {
      forces.push_back(f);
      points.push_back({f, flux(f), 0.0});
    }
  }
  return step;
}

}  // namespace

TEST(FcSearch, InterpolationEndsOnTheBisectionsBracketAndSavesRoundsOnSlowFlows) {
  // Both placements try only the bisection's lattice f_first_low r^k (factor 2, rel_tol 0.05:
  // r = 4^(1/32) = 1.044 meets it, 4^(1/16) does not), so both end on the same cell: the same
  // f_low and f_high, bit for bit. Two fluxes:
  // - the model's onset law, read as a jammed run reads below Q_th (Q = 0): sqrt(Q) is linear in
  //   f above the onset, but every force below Q_th reads the same, so the first guesses land
  //   below and interpolation saves nothing; it must not cost rounds either;
  // - slow flows through Q_th as measured at H = 100 (docs/records/time-to-answer-notebook/notebook.md: Q ~ f^3.5 from
  //   0.9 to 1.3 f_c, arrest at half f_c): interpolation saves rounds.
  const double r = std::pow(4.0, 1.0 / 32.0);
  int rounds_saved = 0;
  for (double phi0 : {0.85, 0.86}) {
    for (double H : {50.0, 100.0, 400.0}) {
      const double Q_th = ja::flux_threshold(H);
      auto jammed_below = [&](double f) { return model_Q(phi0, H, f) > Q_th ? model_Q(phi0, H, f) : 0.0; };
      const double f_th = 1.2 * model_fc(phi0, H);
      auto slow_flows = [&](double f) { return f > 0.5 * f_th ? Q_th * std::pow(f / f_th, 3.5) : 0.0; };
      for (double estimate_error : {0.7, 1.0, 1.6}) {
        for (int flux = 0; flux < 2; ++flux) {
          std::vector<double> bisected, interpolated;
          const auto b = flux == 0
                             ? search_flux(ja::FcPlacement::bisect, phi0, H, estimate_error, jammed_below, bisected)
                             : search_flux(ja::FcPlacement::bisect, phi0, H, estimate_error, slow_flows, bisected);
          const auto i =
              flux == 0 ? search_flux(ja::FcPlacement::interpolate, phi0, H, estimate_error, jammed_below, interpolated)
                        : search_flux(ja::FcPlacement::interpolate, phi0, H, estimate_error, slow_flows, interpolated);
          const std::string where = std::to_string(phi0) + " " + std::to_string(H) + " " +
                                    std::to_string(estimate_error) + " flux " + std::to_string(flux);
          ASSERT_EQ(b.state, "converged") << where;
          ASSERT_EQ(i.state, "converged") << where;
          // To the last bit: a lattice point is computed as bisection computes it.
          EXPECT_EQ(*i.f_low, *b.f_low) << where;
          EXPECT_EQ(*i.f_high, *b.f_high) << where;
          EXPECT_LE(interpolated.size(), bisected.size()) << where;
          if (flux == 1) {
            EXPECT_LT(interpolated.size(), bisected.size()) << where;
            rounds_saved += static_cast<int>(bisected.size() - interpolated.size());
          }
          // Every interpolated force lies on the lattice of the first bracket's lower end.
          const double first_low = interpolated.front();
          for (double f : interpolated) {
            const double k = std::log(f / first_low) / std::log(r);
            EXPECT_NEAR(k, std::round(k), 1e-9) << f;
          }
        }
      }
    }
  }
  EXPECT_GE(rounds_saved, 18);  // at least one round in each of the 18 slow-flow searches
}

TEST(FcSearch, InterpolationPlacesTheZeroOfSqrtQOnTheLatticeAndKeepsToTheBracket) {
  ja::FcSearchOptions options;
  options.placement = ja::FcPlacement::interpolate;
  const double H = 100.0;  // Q_th = 1, sqrt(Q_th) = 1
  const double r = std::pow(4.0, 1.0 / 32.0);
  const double lo = 1e-5, hi = lo * std::pow(r, 16);  // 16 cells
  // sqrt(Q) from 0 at lo to 3 at hi: the zero of sqrt(Q) - 1 lies a third of the way in f.
  const auto step = ja::fc_search_step(options, H, 1e-5, {{lo, 0.0, 0.0}, {hi, 9.0, 0.0}});
  ASSERT_EQ(step.next_f.size(), 1u);
  EXPECT_TRUE(step.interpolated);
  const double k = std::round(std::log((lo + (hi - lo) / 3.0) / lo) / std::log(r));
  EXPECT_NEAR(step.next_f[0] / (lo * std::pow(r, k)), 1.0, 1e-12);
  EXPECT_FALSE(step.final_round);  // k > 1: an "above" there leaves more than one cell
  // A zero next to an end is moved one cell inside; one cell above f_low, an "above" closes the bracket.
  const auto near_low = ja::fc_search_step(options, H, 1e-5, {{lo, 0.99, 0.0}, {hi, 1e4, 0.0}});
  ASSERT_EQ(near_low.next_f.size(), 1u);
  EXPECT_NEAR(near_low.next_f[0] / (lo * r), 1.0, 1e-12);
  EXPECT_TRUE(near_low.final_round);
  const auto near_high = ja::fc_search_step(options, H, 1e-5, {{lo, 0.0, 0.0}, {hi, 1.0001, 0.0}});
  EXPECT_NEAR(near_high.next_f[0] / (lo * std::pow(r, 15)), 1.0, 1e-12);
  EXPECT_FALSE(near_high.final_round);
  // A bracket end off the first bracket's lattice (1.7e-5 in [1e-5, 2e-5], e.g. from a P-section
  // round) is bisected in log f.
  const auto off = ja::fc_search_step(options, H, 1e-5, {{1e-5, 0.0, 0.0}, {2e-5, 9.0, 0.0}, {1.7e-5, 9.0, 0.0}});
  EXPECT_FALSE(off.interpolated);
  EXPECT_NEAR(off.next_f[0], std::sqrt(1.7e-10), 1e-18);
  // Neighbours on the lattice leave nothing to place: converged (rel_tol 0.05, one cell 4.4 %).
  EXPECT_EQ(ja::fc_search_step(options, H, 1e-5, {{lo, 0.0, 0.0}, {hi, 9.0, 0.0}, {lo * r, 9.0, 0.0}}).state,
            "converged");
}

TEST(FcSearch, IllinoisHalvesTheEndThatSurvivedTwoRounds) {
  // The same bracket [lo r^4, hi] of the same first bracket [lo, hi], with the same Q at its
  // ends, reached two ways: with the lower end moved in the last two rounds (lo r^2, then
  // lo r^4, both below), the upper end counts half, so the force moves up towards it; moved
  // once, no weight.
  ja::FcSearchOptions options;
  options.placement = ja::FcPlacement::interpolate;
  const double H = 100.0;
  const double r = std::pow(4.0, 1.0 / 32.0);
  const double lo = 1e-5, hi = lo * std::pow(r, 16);
  const std::vector<ja::FluxPoint> crept = {
      {lo, 0.0, 0.0}, {hi, 16.0, 0.0}, {lo * r * r, 0.0, 0.0}, {lo * std::pow(r, 4), 0.0, 0.0}};
  const std::vector<ja::FluxPoint> direct = {{lo, 0.0, 0.0}, {hi, 16.0, 0.0}, {lo * std::pow(r, 4), 0.0, 0.0}};
  const auto weighted = ja::fc_search_step(options, H, 1e-5, crept);
  const auto plain = ja::fc_search_step(options, H, 1e-5, direct);
  ASSERT_TRUE(weighted.interpolated && plain.interpolated);
  const double a = lo * std::pow(r, 4);
  auto cell = [&](double f) { return std::round(std::log(f / a) / std::log(r)); };
  // sqrt(Q) - 1 from -1 to 3 (plain: zero at a quarter of the way in f), with the upper end
  // halved to 1.5 (zero at 0.4 of the way).
  EXPECT_EQ(cell(plain.next_f[0]), std::round(std::log((a + (hi - a) / 4.0) / a) / std::log(r)));
  EXPECT_EQ(cell(weighted.next_f[0]), std::round(std::log((a + (hi - a) * 0.4) / a) / std::log(r)));
  EXPECT_GT(weighted.next_f[0], plain.next_f[0]);
}

TEST(FcSearch, PSectionTakesFewerRoundsToTheSameBracket) {
  // Two forces per round (two free workers) against one: the same model, the same rel_tol;
  // P-section in log f needs fewer rounds (wall time with two workers) and brackets the same
  // crossing.
  const double phi0 = 0.85, H = 400.0;
  const double estimate = 1.3 * model_fc(phi0, H);
  ja::FcSearchOptions options;
  options.rel_tol = 0.02;
  auto search = [&](int forces, int& rounds, std::size_t& jobs) {
    std::vector<ja::FluxPoint> points;
    ja::FcSearchStep step;
    for (rounds = 0; rounds < 50; ++rounds) {
      step = ja::fc_search_step(options, H, estimate, points, forces);
      if (step.state != "run") break;
      EXPECT_LE(static_cast<int>(step.next_f.size()), std::max(2, forces));
      for (double f : step.next_f) {
        points.push_back({f, model_Q(phi0, H, f) > ja::flux_threshold(H) ? model_Q(phi0, H, f) : 0.0, 0.0});
      }
    }
    jobs = points.size();
    return step;
  };
  int rounds_1 = 0, rounds_2 = 0;
  std::size_t jobs_1 = 0, jobs_2 = 0;
  const auto one = search(1, rounds_1, jobs_1);
  const auto two = search(2, rounds_2, jobs_2);
  ASSERT_EQ(one.state, "converged");
  ASSERT_EQ(two.state, "converged");
  EXPECT_LT(rounds_2, rounds_1);
  EXPECT_LT((*two.f_high - *two.f_low) / *two.f_c, options.rel_tol);
  // Both brackets hold the model's threshold crossing, so they overlap.
  EXPECT_LT(*two.f_low, *one.f_high);
  EXPECT_LT(*one.f_low, *two.f_high);
  // Three interior forces of a bracket are equally spaced in ln f.
  const auto cut = ja::fc_search_step(options, H, estimate, {{1e-5, 0.0, 0.0}, {1.6e-5, 1000.0, 0.0}}, 3);
  ASSERT_EQ(cut.next_f.size(), 3u);
  EXPECT_NEAR(std::log(cut.next_f[1] / cut.next_f[0]), std::log(cut.next_f[2] / cut.next_f[1]), 1e-12);
  EXPECT_NEAR(cut.next_f[1], std::sqrt(1e-5 * 1.6e-5), 1e-18);
  // A bracket that one more force closes gets only one, however many workers are free.
  const auto narrow = ja::fc_search_step(options, H, estimate, {{1e-5, 0.0, 0.0}, {1.03e-5, 1000.0, 0.0}}, 4);
  EXPECT_EQ(narrow.next_f.size(), 1u);
  EXPECT_THROW(ja::fc_search_step(options, H, estimate, {}, 0), std::invalid_argument);
}

TEST(FcSearch, ExpandsWhenTheEstimateIsFarOff) {
  ja::FcSearchOptions options;
  const auto first = ja::fc_search_step(options, 100.0, 1e-4, {});
  ASSERT_EQ(first.state, "run");
  ASSERT_EQ(first.next_f.size(), 2u);
  EXPECT_DOUBLE_EQ(first.next_f[0], 5e-5);
  EXPECT_DOUBLE_EQ(first.next_f[1], 2e-4);
  // Both jammed: go up by the factor from the largest.
  const auto up = ja::fc_search_step(options, 100.0, 1e-4, {{5e-5, 0.0, 0.0}, {2e-4, 0.0, 0.0}});
  ASSERT_EQ(up.state, "run");
  EXPECT_DOUBLE_EQ(up.next_f.at(0), 4e-4);
  // Both flowing: go down from the smallest.
  const auto down = ja::fc_search_step(options, 100.0, 1e-4, {{5e-5, 10.0, 0.0}, {2e-4, 50.0, 0.0}});
  EXPECT_DOUBLE_EQ(down.next_f.at(0), 2.5e-5);
  // f = 0 pressure points are ignored.
  const auto with_zero = ja::fc_search_step(options, 100.0, 1e-4, {{0.0, 0.0, 0.0}});
  EXPECT_EQ(with_zero.next_f.size(), 2u);
}

TEST(FcSearch, FailsOutsideRangeAndPastMaxJobs) {
  ja::FcSearchOptions options;
  options.f_max = 1e-3;
  EXPECT_EQ(ja::fc_search_step(options, 100.0, 1e-4, {{1e-3, 0.0, 0.0}}).state, "failed");
  options.max_jobs = 2;
  const auto step = ja::fc_search_step(options, 100.0, 1e-4, {{5e-5, 0.0, 0.0}, {2e-4, 10.0, 0.0}});
  EXPECT_EQ(step.state, "failed");
  EXPECT_NE(step.reason.find("max_jobs"), std::string::npos);
  ja::FcSearchOptions bad;
  bad.rel_tol = 0.0;
  EXPECT_THROW(ja::validate(bad), std::invalid_argument);
  EXPECT_EQ(ja::uniform_grid_jobs(ja::FcSearchOptions{}), 30);  // ceil(ln 4/ln 1.05) + 1
}

namespace {

// The model's Q at f as settled runs report it (Q_err a relative error `rel`), and where the
// model's Q reaches Q_th: f_th = f_c (1 + eps_th) with Q_th = H^2 sqrt(dphi) alpha eps_th^2.
ja::FluxPoint settled_point(double phi0, double H, double f, double rel) {
  const double Q = model_Q(phi0, H, f);
  return {f, Q, rel * Q};
}

double model_f_threshold(double phi0, double H) {
  const double eps_th = std::sqrt(ja::flux_threshold(H) / (H * H * std::sqrt(phi0 - k_phi_c) * 0.05));
  return model_fc(phi0, H) * (1.0 + eps_th);
}

}  // namespace

TEST(OnsetExtrapolation, RecoversTheThresholdCrossingOfTheModelsParabola) {
  // sqrt(Q) is exactly linear in f above onset in the model (Eq:scaling near onset), so the
  // line through runs at 1.6-2.2 f_c (Q = 19-60 Q_th) extrapolates to the model's f_th and f_c.
  const double phi0 = 0.85, H = 100.0, fc = model_fc(phi0, H);
  std::vector<ja::FluxPoint> settled;
  for (double x : {2.2, 1.6, 3.0, 1.8, 2.0}) settled.push_back(settled_point(phi0, H, x * fc, 0.01));
  settled.push_back({1.2 * fc, 7.0 * ja::flux_threshold(H), 0.0});  // Q < 10 Q_th: not used, whatever it says
  const auto fit = ja::extrapolate_onset(H, settled);
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_EQ(fit.points, ja::k_onset_max_points);  // the four smallest forces above 10 Q_th; 3 f_c left out
  EXPECT_NEAR(fit.f_threshold, model_f_threshold(phi0, H), 1e-9 * fc);
  EXPECT_NEAR(fit.f_zero, fc, 1e-9 * fc);
  EXPECT_LE(fit.f_low, fit.f_threshold);
  EXPECT_GE(fit.f_high, fit.f_threshold);
  EXPECT_LT(fit.chi2_per_dof, 1e-12);
  EXPECT_GT(fit.slope, 0.0);
}

TEST(OnsetExtrapolation, IntervalCoversTheTruthOnNoisyRuns) {
  // 400 searches' worth of three noisy settled runs (3 % Gaussian error on Q, as quoted):
  // the 95 % interval holds the model's f_th in at least 90 % of them, and the estimate is
  // unbiased to 1 %.
  const double phi0 = 0.86, H = 50.0, fc = model_fc(phi0, H), f_th = model_f_threshold(phi0, H);
  std::mt19937_64 rng(11);
  std::normal_distribution<double> unit(0.0, 1.0);
  int covered = 0, trials = 400;
  double mean_error = 0.0;
  for (int t = 0; t < trials; ++t) {
    std::vector<ja::FluxPoint> settled;
    for (double x : {1.7, 2.0, 2.4}) {
      auto p = settled_point(phi0, H, x * fc, 0.03);
      p.Q *= 1.0 + 0.03 * unit(rng);
      settled.push_back(p);
    }
    const auto fit = ja::extrapolate_onset(H, settled);
    ASSERT_TRUE(fit.ok) << fit.reason;
    if (fit.f_low <= f_th && f_th <= fit.f_high) ++covered;
    mean_error += (fit.f_threshold - f_th) / f_th / trials;
  }
  EXPECT_GE(covered, 360) << covered << " of " << trials;
  EXPECT_LT(std::abs(mean_error), 0.01);
}

TEST(OnsetExtrapolation, RefusesTooFewPointsAndAFallingLine) {
  const double H = 100.0, Q_th = ja::flux_threshold(H);
  auto one = ja::extrapolate_onset(H, {{2e-5, 20.0 * Q_th, 0.1}, {1.5e-5, 2.0 * Q_th, 0.1}});
  EXPECT_FALSE(one.ok);
  EXPECT_EQ(one.points, 1);
  EXPECT_NE(one.reason.find("two forces"), std::string::npos) << one.reason;
  const auto falling = ja::extrapolate_onset(H, {{2e-5, 40.0 * Q_th, 0.1}, {3e-5, 20.0 * Q_th, 0.1}});
  EXPECT_FALSE(falling.ok);
  EXPECT_NE(falling.reason.find("does not rise"), std::string::npos) << falling.reason;
  EXPECT_THROW(ja::extrapolate_onset(0.0, {}), std::invalid_argument);
}

TEST(FcSearch, OnsetIntervalPlacesTheNextForcesInsideTheBracket) {
  ja::FcSearchOptions options;
  const double H = 100.0;
  const std::vector<ja::FluxPoint> bracket = {{1e-5, 0.0, 0.0}, {2e-5, 1000.0, 0.0}};
  ja::OnsetExtrapolation onset;
  onset.ok = true;
  onset.f_low = 1.4e-5;
  onset.f_high = 1.5e-5;
  const auto one = ja::fc_search_step(options, H, 1e-5, bracket, 1, &onset);
  ASSERT_EQ(one.next_f.size(), 1u);
  EXPECT_TRUE(one.onset_placed);
  EXPECT_NEAR(one.next_f[0], std::sqrt(1.4e-5 * 1.5e-5), 1e-18);
  const auto two = ja::fc_search_step(options, H, 1e-5, bracket, 2, &onset);
  ASSERT_EQ(two.next_f.size(), 2u);  // the interval's two ends: one round to a 7 % bracket if it holds f_c
  EXPECT_DOUBLE_EQ(two.next_f[0], 1.4e-5);
  EXPECT_DOUBLE_EQ(two.next_f[1], 1.5e-5);
  // Cut by the bracket: its own end (known) is not tried again.
  onset.f_high = 2.5e-5;
  const auto cut = ja::fc_search_step(options, H, 1e-5, bracket, 2, &onset);
  ASSERT_EQ(cut.next_f.size(), 2u);
  EXPECT_DOUBLE_EQ(cut.next_f[0], 1.4e-5);
  EXPECT_NEAR(cut.next_f[1], std::sqrt(1.4e-5 * 2e-5), 1e-18);
  // An interval that does not narrow the bracket, or misses it, or a fit that is not ok:
  // plain bisection (placement bisect, the default; interpolate is tested above).
  for (auto [low, high, ok] :
       {std::tuple{0.5e-5, 3e-5, true}, std::tuple{3e-5, 4e-5, true}, std::tuple{1.4e-5, 1.5e-5, false}}) {
    onset.f_low = low;
    onset.f_high = high;
    onset.ok = ok;
    const auto plain = ja::fc_search_step(options, H, 1e-5, bracket, 1, &onset);
    ASSERT_EQ(plain.next_f.size(), 1u);
    EXPECT_FALSE(plain.onset_placed);
    EXPECT_NEAR(plain.next_f[0], std::sqrt(2e-10), 1e-18);
  }
}

TEST(OnsetExtrapolation, ProbesAreTwoAtMostAndStopWhenTheFitHasItsPoints) {
  ja::OnsetExtrapolation none;
  const auto first = ja::onset_probe_forces(none, 1e-5, 1.5e-5, 0, 0.05);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_NEAR(first[0], 1.6 * std::sqrt(1.5e-10), 1e-18);  // 1.6 and 2 x the bracket's centre
  EXPECT_NEAR(first[1], 2.0 * std::sqrt(1.5e-10), 1e-18);
  // A wide bracket: its centre x 1.6 would lie inside it; the probes go above f_high.
  const auto wide = ja::onset_probe_forces(none, 1e-5, 4e-5, 0, 0.05);
  ASSERT_EQ(wide.size(), 2u);
  EXPECT_NEAR(wide[0], 1.2 * 4e-5, 1e-18);
  EXPECT_NEAR(wide[1], 1.44 * 4e-5, 1e-18);
  ja::OnsetExtrapolation one_point;
  one_point.points = 1;
  EXPECT_EQ(ja::onset_probe_forces(one_point, 1e-5, 4e-5, 0, 0.05).size(), 1u);
  EXPECT_EQ(ja::onset_probe_forces(none, 1e-5, 4e-5, 1, 0.05).size(), 1u);
  EXPECT_TRUE(ja::onset_probe_forces(none, 1e-5, 4e-5, 2, 0.05).empty());  // both spent
  ja::OnsetExtrapolation two;
  two.points = 2;
  EXPECT_TRUE(ja::onset_probe_forces(two, 1e-5, 4e-5, 0, 0.05).empty());
  EXPECT_TRUE(ja::onset_probe_forces(none, 1e-5, 1.1e-5, 0, 0.05).empty());  // within 3 rel_tol: bisect
}

TEST(FcSearch, OnsetExtrapolationReachesTheSameBracketWithFewerRunsNearFc) {
  // The search on the model from a first bracket 4x wide, with and without the onset: probes
  // and runs above 10 Q_th are cheap far from f_c, so what counts is the runs near f_c
  // (within 30 %), where critical slowing down makes them long. The onset search needs fewer.
  const double phi0 = 0.85, H = 200.0, f_th = model_f_threshold(phi0, H);
  ja::FcSearchOptions options;
  options.rel_tol = 0.02;
  auto search = [&](bool use_onset, int& near_fc) {
    std::vector<ja::FluxPoint> points, settled;
    ja::FcSearchStep step;
    near_fc = 0;
    for (int round = 0; round < 50; ++round) {
      const auto onset = ja::extrapolate_onset(H, settled);
      step = ja::fc_search_step(options, H, 1.3 * model_fc(phi0, H), points, 2, use_onset ? &onset : nullptr);
      if (step.state != "run") break;
      auto forces = step.next_f;
      if (use_onset && step.f_low && step.f_high) {
        int probes_done = 0;
        for (const auto& p : settled) probes_done += p.f > *step.f_high ? 1 : 0;
        for (double f : ja::onset_probe_forces(onset, *step.f_low, *step.f_high, probes_done, options.rel_tol)) {
          forces.push_back(f);
        }
      }
      for (double f : forces) {
        const double Q = model_Q(phi0, H, f);
        points.push_back({f, Q > ja::flux_threshold(H) ? Q : 0.0, 0.0});
        if (Q > 0.0) settled.push_back({f, Q, 0.01 * Q});
        if (std::abs(f / f_th - 1.0) < 0.3) ++near_fc;
      }
    }
    return step;
  };
  int near_plain = 0, near_onset = 0;
  const auto plain = search(false, near_plain);
  const auto onset = search(true, near_onset);
  ASSERT_EQ(plain.state, "converged");
  ASSERT_EQ(onset.state, "converged") << onset.reason;
  EXPECT_LT(*onset.f_low, f_th);
  EXPECT_GE(*onset.f_high, f_th);
  EXPECT_LT(near_onset, near_plain) << near_onset << " vs " << near_plain;
}

// Wilson score interval (Wilson 1927): 5 of 10 gives [0.2366, 0.7634]; 0 of 3 gives
// [0, z^2/(n + z^2)] = [0, 0.5615], not the empty interval of the normal approximation.
TEST(Replicas, FlowingFractionHasTheWilsonInterval) {
  const auto half = ja::flowing_fraction(5, 10);
  EXPECT_DOUBLE_EQ(half.fraction, 0.5);
  EXPECT_NEAR(half.low, 0.23659, 1e-5);
  EXPECT_NEAR(half.high, 0.76341, 1e-5);
  const auto none = ja::flowing_fraction(0, 3);
  EXPECT_EQ(none.low, 0.0);
  EXPECT_NEAR(none.high, 1.96 * 1.96 / (3.0 + 1.96 * 1.96), 1e-12);
  const auto all = ja::flowing_fraction(3, 3);
  EXPECT_NEAR(all.low, 1.0 - none.high, 1e-12);  // symmetric
  EXPECT_EQ(all.high, 1.0);
  const auto empty = ja::flowing_fraction(0, 0);
  EXPECT_EQ(empty.low, 0.0);
  EXPECT_EQ(empty.high, 1.0);
  EXPECT_THROW(ja::flowing_fraction(4, 3), std::invalid_argument);
  EXPECT_THROW(ja::flowing_fraction(-1, 3), std::invalid_argument);
}

namespace {
// Runs drawn from P(flow | f) = 1/(1 + exp(-(ln f - ln f_50)/w)) at forces uniform in ln f over
// [f_50/1.4, 1.4 f_50]: the coin flips near f_c with a known answer.
std::vector<ja::SideSample> logistic_runs(std::mt19937_64& rng, int n, double f_50, double w) {
  std::uniform_real_distribution<double> x(std::log(f_50 / 1.4), std::log(f_50 * 1.4)), u(0.0, 1.0);
  std::vector<ja::SideSample> out;
  for (int i = 0; i < n; ++i) {
    const double ln_f = x(rng);
    out.push_back({std::exp(ln_f), u(rng) < 1.0 / (1.0 + std::exp(-(ln_f - std::log(f_50)) / w))});
  }
  return out;
}
}  // namespace

// Many runs: the fit recovers f_50 and the width it was drawn with.
TEST(FlowingLogistic, RecoversFHalfAndTheWidthFromManyRuns) {
  std::mt19937_64 rng(11);
  const double f_50 = 2.5e-5, w = 0.05;
  const auto fit = ja::fit_flowing_logistic(logistic_runs(rng, 2000, f_50, w));
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_TRUE(fit.bounded);
  EXPECT_EQ(fit.runs, 2000);
  EXPECT_NEAR(fit.f_50 / f_50, 1.0, 0.01);
  EXPECT_LT(fit.f_low, f_50);
  EXPECT_GT(fit.f_high, f_50);
  EXPECT_LT(fit.f_high / fit.f_low, 1.03);  // 2000 runs pin f_50 to about 1 %
  EXPECT_NEAR(fit.width / w, 1.0, 0.2);
}

// The 95 % profile interval covers the true f_50 about 95 % of the time with 40 runs spread over
// the band: 200 sets, at least 180 covered (the binomial 99.9 % lower bound for p = 0.95 is 178).
// (A search's runs, bunched at its bracket, cover less: build/bench/flowing_fit_coverage.)
TEST(FlowingLogistic, TheIntervalCoversTheTrueFHalfOnRunsSpreadOverTheBand) {
  std::mt19937_64 rng(5);
  const double f_50 = 1e-5, w = 0.08;
  int covered = 0, fits = 0;
  for (int search = 0; search < 200; ++search) {
    const auto fit = ja::fit_flowing_logistic(logistic_runs(rng, 40, f_50, w));
    if (!fit.ok) continue;
    ++fits;
    if (fit.f_low <= f_50 && f_50 <= fit.f_high) ++covered;
  }
  EXPECT_EQ(fits, 200);
  EXPECT_GE(covered, 180) << covered << " of " << fits;
}

// One run per force and no force answered both ways (a bisection): f_50 inside the bracket,
// the interval around it and short of the runs beyond (0.8 and 1.25 below and above);
// all on one side, no runs, or a bad force: no fit, said why.
TEST(FlowingLogistic, SeparableRunsPutFHalfInTheBracketAndOneSidedOnesGiveNoFit) {
  std::vector<ja::SideSample> bisection = {{0.5, false}, {0.8, false}, {0.95, false},
                                           {1.0, true},  {1.25, true}, {2.0, true}};
  const auto fit = ja::fit_flowing_logistic(bisection);
  ASSERT_TRUE(fit.ok) << fit.reason;
  EXPECT_TRUE(fit.bounded);
  EXPECT_GT(fit.f_50, 0.95);
  EXPECT_LT(fit.f_50, 1.0);
  EXPECT_LT(fit.f_low, 0.95);
  EXPECT_GT(fit.f_high, 1.0);
  EXPECT_GT(fit.f_low, 0.8);
  EXPECT_LT(fit.f_high, 1.25);
  EXPECT_NEAR(fit.width, ja::k_logistic_width_min, 1e-12);
  // Replicas that answer both ways at the ends widen the transition and the interval.
  auto replicated = bisection;
  for (const auto& extra : std::vector<ja::SideSample>{{0.95, true}, {0.95, false}, {1.0, false}, {1.0, true}}) {
    replicated.push_back(extra);
  }
  const auto wider = ja::fit_flowing_logistic(replicated);
  ASSERT_TRUE(wider.ok);
  EXPECT_GT(wider.width, 10 * ja::k_logistic_width_min);
  EXPECT_GT(wider.f_high / wider.f_low, fit.f_high / fit.f_low);
  EXPECT_EQ(wider.runs, 10);
  EXPECT_EQ(wider.flowing, 5);
  // A bracket far narrower than the range's 400th (a bisection to rel_tol 1e-3 from [0.5, 2]):
  // f_50 still inside it.
  std::vector<ja::SideSample> fine = {{0.5, false}, {2.0, true}};
  double low = 0.5, high = 2.0;
  const double crossing = 1.0137;
  while ((high - low) / high > 1e-3) {
    const double mid = std::sqrt(low * high);
    fine.push_back({mid, mid > crossing});
    (mid > crossing ? high : low) = mid;
  }
  const auto narrow = ja::fit_flowing_logistic(fine);
  ASSERT_TRUE(narrow.ok);
  EXPECT_GT(narrow.f_50, low);
  EXPECT_LT(narrow.f_50, high);
  EXPECT_LT(narrow.f_low, low);
  EXPECT_GT(narrow.f_high, high);
  // Sides that do not follow f (flows below, arrests above) fit only with w at its ceiling: said.
  const auto reversed = ja::fit_flowing_logistic({{1.0, true}, {1.1, true}, {1.2, false}, {1.3, false}});
  EXPECT_NE(reversed.reason.find("ceiling"), std::string::npos) << reversed.reason;
  const auto below = ja::fit_flowing_logistic({{1.0, false}, {2.0, false}});
  EXPECT_FALSE(below.ok);
  EXPECT_NE(below.reason.find("every run stays below"), std::string::npos) << below.reason;
  EXPECT_FALSE(ja::fit_flowing_logistic({}).ok);
  EXPECT_THROW(ja::fit_flowing_logistic({{0.0, true}, {1.0, false}}), std::invalid_argument);
  EXPECT_THROW(ja::fit_flowing_logistic({{std::nan(""), true}}), std::invalid_argument);
}
