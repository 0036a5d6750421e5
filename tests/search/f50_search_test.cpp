// The f50 search's evaluation (server/search evaluate_f50_search, label unit): a series' jobs
// as the store would give them, in memory, with no HTTP and no store. The search driven round by
// round against sides drawn from a logistic band converges on the band's f_50 on fresh seeds;
// its states for a cancelled sweep, a missing or non-positive Pi and runs in flight.
#include <cmath>
#include <cstdint>
#include <random>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/analysis/f50_estimate.hpp"
#include "jamflow/analysis/threshold.hpp"
#include "jamflow/search/f50_search.hpp"

namespace js = jamflow::search;
namespace ja = jamflow::analysis;
using jamflow::store::JobState;
using jamflow::sweep::JobPoint;

namespace {

constexpr double k_phi0 = 0.85, k_H = 50.0, k_Pi = 0.0127;

js::FcSearchRequest request_of(int max_jobs) {
  js::FcSearchRequest request;
  request.design.ci = 0.1;
  request.design.max_jobs = max_jobs;
  request.mu_s = 0.09;
  for (int k = 1; k <= max_jobs; ++k) request.seed_pool.push_back(static_cast<std::uint64_t>(1000 + k));
  return request;
}

// The f = 0 job that measures Pi(phi0): done, with the family's relaxed pressure.
JobPoint pi_job(std::int64_t id, std::optional<double> Pi, JobState state = JobState::done) {
  JobPoint p;
  p.id = id;
  p.state = state;
  p.phi0 = p.phi0_realised = k_phi0;
  p.H = k_H;
  p.seed = 1001;
  p.has_result = state == JobState::done;
  p.status = "jammed";
  p.Pi = Pi;
  return p;
}

// A forced run the classify rule answered: above Q_th (flowing at 3 Q_th) or below (arrested).
JobPoint classified_run(std::int64_t id, double f, std::uint64_t seed, bool flows) {
  JobPoint p;
  p.id = id;
  p.state = JobState::done;
  p.phi0 = p.phi0_realised = k_phi0;
  p.H = k_H;
  p.f = f;
  p.seed = seed;
  p.has_result = true;
  p.stop_rule = "classify";
  p.stop_reason = "classified";
  p.status = flows ? "flowing" : "jammed";
  p.Q = flows ? 3.0 * ja::flux_threshold(k_H) : 0.0;
  return p;
}

}  // namespace

TEST(F50Search, DrivenRoundByRoundItConvergesOnTheBandsF50OnFreshSeeds) {
  // The true band sits a factor 1.4 above the continuum estimate the prior is centred on.
  const double f_estimate = ja::continuum_fc(0.09, k_Pi, k_phi0, k_H);
  const double f50 = 1.4 * f_estimate, w = 0.05;
  const auto request = request_of(128);
  std::vector<JobPoint> points{pi_job(1, k_Pi)};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  js::F50SearchState state;
  for (int pass = 0; pass < 200; ++pass) {
    state = js::evaluate_f50_search(request, points, false, 2);
    ASSERT_EQ(state.series.size(), 1U);
    if (state.state != "running") break;
    const auto& series = state.series.front();
    ASSERT_EQ(series.state, "run") << series.reason;
    ASSERT_FALSE(series.round.runs.empty());
    for (const auto& [f, seed] : series.round.runs) {
      const bool flows = u(rng) < 1.0 / (1.0 + std::exp(-(std::log(f / f50)) / w));
      points.push_back(classified_run(static_cast<std::int64_t>(points.size()) + 1, f, seed, flows));
    }
  }
  ASSERT_EQ(state.state, "converged");
  const auto& series = state.series.front();
  ASSERT_TRUE(series.f_estimate.has_value());
  EXPECT_DOUBLE_EQ(*series.f_estimate, f_estimate);
  const auto& e = series.round.estimate;
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_LE(e.half_width, request.design.ci);
  EXPECT_LT(e.ci_low, f50);
  EXPECT_GT(e.ci_high, f50);
  // Every forced run on a seed of the pool that no other run of the series took.
  std::set<std::uint64_t> seeds;
  for (const auto& run : series.listed) {
    EXPECT_TRUE(seeds.insert(run.seed).second) << "seed " << run.seed << " used twice";
    EXPECT_TRUE(run.side == "above" || run.side == "below");
  }
  EXPECT_EQ(static_cast<int>(seeds.size()), e.runs);
  EXPECT_EQ(state.jobs_used, static_cast<std::int64_t>(points.size()));
}

TEST(F50Search, RunsInFlightAreWaitedForAndListedWithoutASide) {
  const auto request = request_of(16);
  std::vector<JobPoint> points{pi_job(1, k_Pi)};
  const auto first = js::evaluate_f50_search(request, points, false, 2);
  ASSERT_EQ(first.series.front().state, "run");
  ASSERT_EQ(first.series.front().round.runs.size(), 2U);
  for (const auto& [f, seed] : first.series.front().round.runs) {
    JobPoint running = classified_run(static_cast<std::int64_t>(points.size()) + 1, f, seed, false);
    running.state = JobState::running;
    running.has_result = false;
    points.push_back(running);
  }
  // No free worker and every run in flight: the series waits, and lists both runs unanswered.
  const auto waiting = js::evaluate_f50_search(request, points, false, 0);
  EXPECT_EQ(waiting.state, "running");
  EXPECT_EQ(waiting.series.front().state, "waiting");
  ASSERT_EQ(waiting.series.front().listed.size(), 2U);
  for (const auto& run : waiting.series.front().listed) EXPECT_EQ(run.side, "");
}

TEST(F50Search, ACancelledSweepIsCancelled) {
  const auto state = js::evaluate_f50_search(request_of(16), {pi_job(1, k_Pi)}, true, 2);
  EXPECT_EQ(state.state, "cancelled");
  EXPECT_EQ(state.series.front().state, "cancelled");
  EXPECT_TRUE(state.series.front().round.runs.empty());
}

TEST(F50Search, WithoutPiItWaitsOrFailsAndSaysWhy) {
  const auto pending = js::evaluate_f50_search(request_of(16), {pi_job(1, std::nullopt, JobState::queued)}, false, 2);
  EXPECT_EQ(pending.series.front().state, "waiting");
  EXPECT_NE(pending.series.front().reason.find("queued or running"), std::string::npos);
  // Pi <= 0: phi0 is below jamming, there is no f_c to find.
  const auto below = js::evaluate_f50_search(request_of(16), {pi_job(1, 0.0)}, false, 2);
  EXPECT_EQ(below.state, "failed");
  EXPECT_NE(below.series.front().reason.find("below jamming"), std::string::npos) << below.series.front().reason;
}

// The f_c that /collapse reads (series_critical_force): f_50 from a grid of forces x fresh seeds,
// the bracket from one seed's forces (its runs are one sample: no interval), else none.
TEST(SeriesCriticalForce, AGridOfFreshSeedsGivesF50AndOneSeedItsBracket) {
  const double f50 = 4e-5, w = 0.1;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<JobPoint> grid;
  std::vector<ja::FluxPoint> grid_flux;
  for (int k = 0; k < 6; ++k) {
    const double f = f50 * std::exp(0.08 * (k - 2.5));
    for (int s = 0; s < 8; ++s) {
      const bool flows = u(rng) < 1.0 / (1.0 + std::exp(-(std::log(f) - std::log(f50)) / w));
      grid.push_back(classified_run(10 + 8 * k + s, f, static_cast<std::uint64_t>(500 + 8 * k + s), flows));
      grid_flux.push_back({f, grid.back().Q, 0.0});
    }
  }
  std::vector<const JobPoint*> grid_series;
  for (const auto& p : grid) grid_series.push_back(&p);
  const auto from_grid = js::series_critical_force(ja::critical_force(k_H, grid_flux), js::grid_f50(k_H, grid_series));
  ASSERT_EQ(from_grid.rule, "f50");
  ASSERT_TRUE(from_grid.f_c && from_grid.ci_low && from_grid.ci_high);
  EXPECT_LT(*from_grid.ci_low, f50);
  EXPECT_GT(*from_grid.ci_high, f50);
  EXPECT_LT(*from_grid.ci_low, *from_grid.f_c);
  EXPECT_GT(*from_grid.ci_high, *from_grid.f_c);

  // One seed over the same forces: below at the two smallest, above from the third on.
  std::vector<JobPoint> one_seed;
  std::vector<ja::FluxPoint> one_seed_flux;
  for (int k = 0; k < 6; ++k) {
    one_seed.push_back(classified_run(100 + k, f50 * std::exp(0.08 * (k - 2.5)), 77, k >= 2));
    one_seed_flux.push_back({one_seed.back().f, one_seed.back().Q, 0.0});
  }
  std::vector<const JobPoint*> one_seed_series;
  for (const auto& p : one_seed) one_seed_series.push_back(&p);
  const auto bracket = ja::critical_force(k_H, one_seed_flux);
  const auto from_one_seed = js::series_critical_force(bracket, js::grid_f50(k_H, one_seed_series));
  EXPECT_EQ(from_one_seed.rule, "bracket");
  ASSERT_TRUE(from_one_seed.f_c);
  EXPECT_DOUBLE_EQ(*from_one_seed.f_c, one_seed[2].f);
  EXPECT_FALSE(from_one_seed.ci_low || from_one_seed.ci_high);

  // All above: no bracket; with no estimate either, no f_c.
  const auto none = js::series_critical_force(ja::critical_force(k_H, {{f50, 1.0, 0.0}}), ja::F50Estimate{});
  EXPECT_EQ(none.rule, "none");
  EXPECT_FALSE(none.f_c);
}
