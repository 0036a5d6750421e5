// The adaptive design of the f_c search (search/f50_design.hpp): where it runs, on which seeds,
// and when it stops, against sides drawn from known bands.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <vector>

#include "jamflow/search/f50_design.hpp"

namespace js = jamflow::search;

namespace {

std::vector<std::uint64_t> pool_of(std::uint64_t n) {
  std::vector<std::uint64_t> pool;
  for (std::uint64_t k = 1; k <= n; ++k) pool.push_back(100 + k);
  return pool;
}

struct Band {
  double f50, w;
  bool flows(std::mt19937_64& rng, double f) const {
    return std::uniform_real_distribution<double>(0.0, 1.0)(rng) < 1.0 / (1.0 + std::exp(-std::log(f / f50) / w));
  }
};

// Runs the design with `workers` runs per round until it stops; returns the last round.
js::Round run(const js::DesignOptions& options, js::SeriesRuns& series, const Band& band, std::mt19937_64& rng,
              const std::vector<std::uint64_t>& pool, int workers) {
  for (int rounds = 0; rounds < 1000; ++rounds) {
    auto round = js::next_round(options, series, pool, workers);
    if (round.phase != js::Phase::run) return round;
    for (const auto& [f, seed] : round.runs) {
      series.answered.emplace_back(f, seed, band.flows(rng, f));
      series.seeds_used.push_back(seed);
    }
  }
  ADD_FAILURE() << "the design never stopped";
  return {};
}

}  // namespace

TEST(F50Design, TheFirstRoundRunsNearTheEstimateOnFreshSeeds) {
  js::SeriesRuns series;
  series.f_estimate = 3e-5;
  const auto pool = pool_of(10);
  const auto round = js::next_round({}, series, pool, 2);
  ASSERT_EQ(round.phase, js::Phase::run);
  ASSERT_EQ(round.runs.size(), 2U);
  EXPECT_EQ(round.runs[0].second, 101U);
  EXPECT_EQ(round.runs[1].second, 102U);
  // The first at the estimate, the second where it splits the prior's range (f_est/30 .. 30 f_est).
  EXPECT_NEAR(std::log(round.runs[0].first / 3e-5), 0.0, 0.4);
  EXPECT_GT(std::abs(std::log(round.runs[1].first / round.runs[0].first)), 0.5);
  for (const auto& [f, seed] : round.runs) {
    EXPECT_GT(f, 3e-5 / 30);
    EXPECT_LT(f, 3e-5 * 30);
  }
  // A series with nothing in flight gets a run even when no worker is free.
  EXPECT_EQ(js::next_round({}, series, pool, 0).runs.size(), 1U);
}

TEST(F50Design, ConvergesOnTheTrueF50WithEverySeedFresh) {
  std::mt19937_64 rng(21);
  const Band band{1.3e-5, 0.05};
  js::SeriesRuns series;
  series.f_estimate = 1e-5;
  const auto pool = pool_of(200);
  js::DesignOptions options;
  options.ci = 0.1;
  const auto last = run(options, series, band, rng, pool, 2);
  ASSERT_EQ(last.phase, js::Phase::converged) << last.reason;
  EXPECT_LE(last.estimate.half_width, 0.1);
  EXPECT_LE(last.estimate.ci_low, band.f50);
  EXPECT_GE(last.estimate.ci_high, band.f50);
  std::set<std::uint64_t> seeds(series.seeds_used.begin(), series.seeds_used.end());
  EXPECT_EQ(seeds.size(), series.answered.size());
  EXPECT_EQ(last.estimate.seeds, static_cast<int>(series.answered.size()));
}

// The bisection's "expands when the estimate is far off", for the design: a continuum estimate
// 8 times too high or too low (a poor mu_s) still ends on an interval that holds f_50, since the
// prior spans f_est/30 to 30 f_est and every round goes where the posterior is.
TEST(F50Design, ConvergesWhenTheEstimateIsFarOff) {
  const Band band{2e-5, 0.05};
  for (const double off : {8.0, 1.0 / 8.0}) {
    std::mt19937_64 rng(5);
    js::SeriesRuns series;
    series.f_estimate = band.f50 * off;
    js::DesignOptions options;
    options.ci = 0.15;
    const auto last = run(options, series, band, rng, pool_of(200), 2);
    ASSERT_EQ(last.phase, js::Phase::converged) << "estimate x " << off << ": " << last.reason;
    EXPECT_LE(last.estimate.ci_low, band.f50) << "estimate x " << off;
    EXPECT_GE(last.estimate.ci_high, band.f50) << "estimate x " << off;
  }
}

TEST(F50Design, TheIntervalHoldsTheTruthOnMostSearches) {
  // 100 searches of a wide band (w = 0.15) to ci 0.1; a 95 % interval misses about 5.
  std::mt19937_64 rng(4);
  const auto pool = pool_of(400);
  js::DesignOptions options;
  options.max_jobs = 64;  // most stop there: a fast test
  int covered = 0;
  for (int s = 0; s < 100; ++s) {
    const Band band{1e-4 * std::exp(std::uniform_real_distribution<double>(-0.5, 0.5)(rng)), 0.15};
    js::SeriesRuns series;
    series.f_estimate = 1e-4;
    const auto last = run(options, series, band, rng, pool, 2);
    covered += last.estimate.ci_low <= band.f50 && band.f50 <= last.estimate.ci_high;
  }
  EXPECT_GE(covered, 88);
}

TEST(F50Design, StopsAtMaxJobsAndNamesIt) {
  std::mt19937_64 rng(2);
  js::SeriesRuns series;
  series.f_estimate = 1e-4;
  js::DesignOptions options;
  options.ci = 0.01;
  options.max_jobs = 10;
  const auto pool = pool_of(50);
  const auto last = run(options, series, {1e-4, 0.1}, rng, pool, 3);
  EXPECT_EQ(last.phase, js::Phase::stopped);
  EXPECT_EQ(series.answered.size(), 10U);
  EXPECT_NE(last.reason.find("max_jobs = 10"), std::string::npos) << last.reason;
}

TEST(F50Design, StopsWhenThePoolIsUsedUp) {
  std::mt19937_64 rng(2);
  js::SeriesRuns series;
  series.f_estimate = 1e-4;
  const auto pool = pool_of(5);
  const auto last = run({}, series, {1e-4, 0.1}, rng, pool, 2);
  EXPECT_EQ(last.phase, js::Phase::stopped);
  EXPECT_EQ(series.answered.size(), 5U);
  EXPECT_NE(last.reason.find("every seed of the pool (5)"), std::string::npos) << last.reason;
}

TEST(F50Design, RunsInFlightAreWaitedForAndPlacedBeside) {
  std::mt19937_64 rng(8);
  js::SeriesRuns series;
  series.f_estimate = 1e-4;
  const auto pool = pool_of(200);
  const auto last = run({}, series, {1e-4, 0.05}, rng, pool, 2);
  ASSERT_EQ(last.phase, js::Phase::converged);
  // The same answered runs with one still running: nothing more to place, wait for it.
  series.pending_f = {1e-4};
  EXPECT_EQ(js::next_round({}, series, pool, 2).phase, js::Phase::waiting);
  // Unconverged with runs in flight and no worker free: wait; with one free, place one force
  // beside the one in flight (not on top of it).
  js::SeriesRuns early;
  early.f_estimate = 1e-4;
  const double f0 = js::next_round({}, early, pool, 1).runs.at(0).first;
  early.pending_f = {f0};
  early.seeds_used = {101};
  EXPECT_EQ(js::next_round({}, early, pool, 0).phase, js::Phase::waiting);
  const auto beside = js::next_round({}, early, pool, 1);
  ASSERT_EQ(beside.runs.size(), 1U);
  EXPECT_EQ(beside.runs[0].second, 102U);
  EXPECT_GT(std::abs(std::log(beside.runs[0].first / f0)), 0.05);
}

TEST(F50Design, ValidateNamesTheField) {
  js::DesignOptions options;
  options.ci = 0.001;
  try {
    js::validate(options);
    FAIL() << "ci 0.001 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ci must be in [0.01, 1]"), std::string::npos) << e.what();
  }
  options.ci = 0.1;
  options.max_jobs = 1;
  EXPECT_THROW(js::validate(options), std::invalid_argument);
  options.max_jobs = 64;
  options.w_low = 0.6;
  try {
    js::validate(options);
    FAIL() << "w_low 0.6 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("w_low must be in (0, 0.5), got 0.6"), std::string::npos) << e.what();
  }
}
