// f_50 and its credible interval (analysis/f50_estimate.hpp) on sides drawn from known bands.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "jamflow/analysis/f50_estimate.hpp"

namespace ja = jamflow::analysis;

namespace {

constexpr double k_f50 = 1e-4;

bool flows(std::mt19937_64& rng, double f, double f50, double w) {
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng) < 1.0 / (1.0 + std::exp(-std::log(f / f50) / w));
}

// n runs on fresh seeds, forces log-uniform over f50/2 .. 2 f50.
std::vector<ja::SampleRun> band(std::mt19937_64& rng, int n, double w) {
  std::vector<ja::SampleRun> runs;
  std::uniform_real_distribution<double> ln_f(std::log(k_f50 / 2), std::log(k_f50 * 2));
  for (int k = 0; k < n; ++k) {
    const double f = std::exp(ln_f(rng));
    runs.emplace_back(f, static_cast<std::uint64_t>(k + 1), flows(rng, f, k_f50, w));
  }
  return runs;
}

}  // namespace

// Eq:fc, f_c = 2 mu_s Pi/(rho_s phi0 H) with rho_s = 4/pi: the prior's centre.
TEST(F50Estimate, TheContinuumEstimateIsEqFc) {
  EXPECT_NEAR(ja::continuum_fc(0.1, 0.0127, 0.85, 50.0), 2.0 * 0.1 * 0.0127 / (4.0 / M_PI * 0.85 * 50.0), 1e-18);
  EXPECT_DOUBLE_EQ(ja::continuum_fc(0.2, 0.0127, 0.85, 50.0), 2.0 * ja::continuum_fc(0.1, 0.0127, 0.85, 50.0));
  EXPECT_THROW(ja::continuum_fc(0.1, 0.0127, 0.85, 0.0), std::invalid_argument);
  EXPECT_THROW(ja::continuum_fc(0.1, 0.0127, 0.0, 50.0), std::invalid_argument);
}

TEST(F50Estimate, RecoversTheBandFromManyRuns) {
  std::mt19937_64 rng(7);
  const auto runs = band(rng, 2000, 0.1);
  const auto e = ja::estimate_f50(runs, ja::prior_around(k_f50 * 1.3, 1e-9, 10.0));
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_NEAR(e.f_c / k_f50, 1.0, 0.02);
  EXPECT_NEAR(e.w / 0.1, 1.0, 0.25);
  EXPECT_LE(e.ci_low, k_f50);
  EXPECT_GE(e.ci_high, k_f50);
  EXPECT_LT(e.half_width, 0.03);
  EXPECT_TRUE(e.bounded);
  EXPECT_EQ(e.runs, 2000);
  EXPECT_EQ(e.seeds, 2000);
}

TEST(F50Estimate, TheIntervalHoldsTheTrueF50OnFixedDesigns) {
  // 200 sets of 30 runs at w = 0.1: a 95 % interval should miss about 10 of them.
  std::mt19937_64 rng(11);
  int covered = 0;
  for (int s = 0; s < 200; ++s) {
    const auto e = ja::estimate_f50(band(rng, 30, 0.1), ja::prior_around(k_f50, 1e-9, 10.0));
    ASSERT_TRUE(e.ok);
    covered += e.ci_low <= k_f50 && k_f50 <= e.ci_high;
  }
  EXPECT_GE(covered, 180);
}

TEST(F50Estimate, RunsOfOneSeedCountAsOneSample) {
  // Each run repeated four times on its own seed says no more than the run once.
  std::mt19937_64 rng(3);
  const auto once = band(rng, 20, 0.1);
  std::vector<ja::SampleRun> repeated;
  for (const auto& r : once) {
    for (int k = 0; k < 4; ++k) repeated.push_back(r);
  }
  const auto prior = ja::prior_around(k_f50, 1e-9, 10.0);
  const auto a = ja::estimate_f50(once, prior);
  const auto b = ja::estimate_f50(repeated, prior);
  EXPECT_NEAR(b.f_c / a.f_c, 1.0, 1e-9);
  EXPECT_NEAR(b.ci_low / a.ci_low, 1.0, 1e-9);
  EXPECT_NEAR(b.ci_high / a.ci_high, 1.0, 1e-9);
  EXPECT_EQ(b.runs, 80);
  EXPECT_EQ(b.seeds, 20);
  // The same 80 runs on 80 seeds are 80 samples: a narrower interval.
  for (std::size_t k = 0; k < repeated.size(); ++k) repeated[k].seed = k + 1;
  EXPECT_LT(ja::estimate_f50(repeated, prior).half_width, 0.7 * a.half_width);
}

TEST(F50Estimate, OneSidedRunsAreNotBounded) {
  const auto prior = ja::prior_around(k_f50, 1e-9, 10.0);
  EXPECT_FALSE(ja::estimate_f50({}, prior).ok);
  const auto all_flow = ja::estimate_f50({{2e-4, 1, true}, {3e-4, 2, true}}, prior);
  ASSERT_TRUE(all_flow.ok);
  EXPECT_FALSE(all_flow.bounded);
  EXPECT_NE(all_flow.reason.find("every run flows"), std::string::npos);
  EXPECT_LT(all_flow.ci_low, 2e-4);
  const auto none = ja::estimate_f50({{2e-4, 1, false}}, prior);
  EXPECT_FALSE(none.bounded);
  EXPECT_GT(none.ci_high, 2e-4);
  EXPECT_THROW(ja::estimate_f50({{-1.0, 1, true}}, prior), std::invalid_argument);
}

TEST(F50Estimate, SeparableRunsPutF50InTheirGap) {
  // A bisection's runs: every run below lies at a lower f than every run that flows.
  const std::vector<ja::SampleRun> runs{{0.5e-4, 1, false}, {2e-4, 2, true},   {1e-4, 3, false},
                                        {1.4e-4, 4, true},  {1.2e-4, 5, true}, {1.1e-4, 6, false}};
  const auto e = ja::estimate_f50(runs, ja::prior_around(1e-4, 1e-9, 10.0));
  ASSERT_TRUE(e.ok);
  EXPECT_GT(e.f_c, 1.1e-4 * 0.97);
  EXPECT_LT(e.f_c, 1.2e-4 * 1.03);
  // Six runs cannot tell a sharp band from a wide one: the interval is wider than the gap.
  EXPECT_LT(e.ci_low, 1.1e-4);
  EXPECT_GT(e.ci_high, 1.2e-4);
}

TEST(F50Estimate, ARunAtTheMedianTeachesMoreThanOneFarOut) {
  std::mt19937_64 rng(5);
  const ja::F50Posterior posterior(band(rng, 10, 0.1), ja::prior_around(k_f50, 1e-9, 10.0));
  const double centre = posterior.ln_f50_quantile(0.5);
  const double at_centre[] = {centre};
  const double far_out[] = {centre + 3.0};
  const double now = posterior.expected_variance({});
  EXPECT_LT(posterior.expected_variance(at_centre), now);
  EXPECT_LT(posterior.expected_variance(at_centre), posterior.expected_variance(far_out));
  EXPECT_NEAR(posterior.expected_variance(far_out), now, 1e-2 * now);
}

namespace {

// n runs on fresh seeds as above, each with the latent ln(Q/Q_th) = b (ln f - ln f50) + b w eps
// of the censored model (eps logistic): its side, and its steady Q where that lies in the window.
std::vector<ja::SampleRun> band_with_Q(std::mt19937_64& rng, int n, double w, double slope) {
  std::vector<ja::SampleRun> runs;
  std::uniform_real_distribution<double> ln_f(std::log(k_f50 / 2), std::log(k_f50 * 2));
  std::uniform_real_distribution<double> u(1e-12, 1.0 - 1e-12);
  for (int k = 0; k < n; ++k) {
    const double f = std::exp(ln_f(rng));
    const double p = u(rng);
    const double ln_Q = slope * (std::log(f / k_f50) + w * std::log(p / (1.0 - p)));
    ja::SampleRun run{f, static_cast<std::uint64_t>(k + 1), ln_Q > 0.0};
    if (std::exp(ln_Q) >= ja::k_steady_Q_low && std::exp(ln_Q) <= ja::k_steady_Q_high) run.Q = std::exp(ln_Q);
    runs.push_back(run);
  }
  return runs;
}

std::vector<ja::SampleRun> sides_only(std::vector<ja::SampleRun> runs) {
  for (auto& r : runs) r.Q.reset();
  return runs;
}

}  // namespace

TEST(F50Estimate, SteadyQNarrowsTheIntervalWhereTheFlowIsContinuous) {
  std::mt19937_64 rng(17);
  const auto prior = ja::prior_around(k_f50, 1e-9, 10.0);
  double with_Q = 0.0, without = 0.0;
  for (int s = 0; s < 20; ++s) {
    const auto runs = band_with_Q(rng, 30, 0.1, 3.0);
    const auto e = ja::estimate_f50(runs, prior);
    const auto sides = ja::estimate_f50(sides_only(runs), prior);
    ASSERT_GT(e.steady_Q_runs, 0);
    EXPECT_EQ(sides.steady_Q_runs, 0);
    EXPECT_EQ(sides.Q_slope, 0.0);
    with_Q += e.half_width;
    without += sides.half_width;
  }
  EXPECT_LT(with_Q, 0.95 * without);  // measured: 0.90
  // Many runs: f_50, w and the slope d ln Q / d ln f come back.
  const auto e = ja::estimate_f50(band_with_Q(rng, 300, 0.1, 3.0), prior);
  EXPECT_NEAR(e.f_c / k_f50, 1.0, 0.03);
  EXPECT_NEAR(e.w / 0.1, 1.0, 0.25);
  EXPECT_NEAR(e.Q_slope / 3.0, 1.0, 0.25);
}

TEST(F50Estimate, TheIntervalWithSteadyQHoldsTheTrueF50OnFixedDesigns) {
  // 100 sets of 30 runs at w = 0.1, b = 3 (the slope at H = 100): a 95 % interval misses about 5.
  std::mt19937_64 rng(19);
  int covered = 0;
  for (int s = 0; s < 100; ++s) {
    const auto e = ja::estimate_f50(band_with_Q(rng, 30, 0.1, 3.0), ja::prior_around(k_f50, 1e-9, 10.0));
    covered += e.ci_low <= k_f50 && k_f50 <= e.ci_high;
  }
  EXPECT_GE(covered, 88);
}

TEST(F50Estimate, SteadyQOnlyAboveTheThresholdIsLeftOut) {
  // H = 50: the runs below Q_th arrest, the flowing branch starts near 2.6 Q_th. No run flowed
  // steadily below Q_th, so the flow is not known to be continuous and Q does not enter.
  std::mt19937_64 rng(23);
  auto runs = band(rng, 30, 0.1);
  for (auto& r : runs) {
    if (r.flows) r.Q = 2.6 * std::pow(r.f / k_f50, 0.5);
  }
  const auto prior = ja::prior_around(k_f50, 1e-9, 10.0);
  const auto e = ja::estimate_f50(runs, prior);
  const auto sides = ja::estimate_f50(sides_only(runs), prior);
  EXPECT_EQ(e.steady_Q_runs, 0);
  EXPECT_EQ(e.f_c, sides.f_c);
  EXPECT_EQ(e.ci_low, sides.ci_low);
  EXPECT_EQ(e.ci_high, sides.ci_high);
  // One run that flowed steadily below Q_th turns the window on.
  runs.emplace_back(0.9 * k_f50, 999, false, 0.7);
  EXPECT_GT(ja::estimate_f50(runs, prior).steady_Q_runs, 1);
}

TEST(F50Estimate, ASteadyQMustAgreeWithItsSide) {
  const auto prior = ja::prior_around(k_f50, 1e-9, 10.0);
  try {
    ja::estimate_f50({{1e-4, 1, true, 0.8}}, prior);
    FAIL() << "a flowing run with Q = 0.8 Q_th accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("steady Q / Q_th and its side disagree"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ja::estimate_f50({{1e-4, 1, false, -0.5}}, prior), std::invalid_argument);
  EXPECT_THROW(ja::estimate_f50({{1e-4, 1, false, std::nan("")}}, prior), std::invalid_argument);
}
