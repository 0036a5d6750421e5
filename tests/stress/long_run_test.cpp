// A long run: 1e6 steps on a small scene (N = 46) in a disordered flow (Q = 0.13, fluctuating;
// a faster flow of this scene is an ordered plug). The plates keep balancing the body force
// over the whole run (checked on the averaging window at each quarter), no mass is lost or
// created, no disk leaves the channel, and a checkpoint taken in the middle restores into a
// run whose result is bit-identical to the uninterrupted one.
#include <cmath>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/memory_estimate.hpp"
#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "stress_checks.hpp"

namespace jamflow {
namespace {

// prep_time 50 is 1000 steps and production 49950 is 999000 more: 1e6 steps in all at dt = 0.05.
constexpr const char* k_scene = R"({"phi0": 0.85, "H": 8, "L": 8, "f": 1e-3, "seed": 11, "prep_time": 50,
                                    "stop": {"rule": "fixed", "time": 49950}})";
constexpr double k_production = 49950.0;

nlohmann::json physics_of(nlohmann::json result) {
  result.erase("wall_seconds");
  result.erase("particle_steps_per_s");
  return result;
}

void expect_disks_in_channel(const State& state) {
  const double half_height = state.channel.half_height();
  for (std::size_t i = 0; i < state.size(); ++i) {
    ASSERT_TRUE(std::isfinite(state.x[i]) && std::isfinite(state.vx[i]) && std::isfinite(state.vz[i])) << i;
    ASSERT_LT(std::abs(state.z[i]), half_height) << "disk " << i << " left the channel";
  }
}

TEST(LongRun, MillionStepsWithoutDriftAndBitIdenticalAcrossACheckpoint) {
  const Scene scene = parse_scene_text(k_scene);
  Simulation simulation(scene);
  const std::size_t n = simulation.state().size();
  const double mass = simulation.state().total_mass();
  std::vector<double> balance_at_quarter, flux_at_quarter;
  std::vector<unsigned char> middle;
  int next_quarter = 1;
  ASSERT_TRUE(simulation.run([&](const Progress& progress) {
    if (progress.phase != Phase::produce) return true;
    if (next_quarter <= 3 && progress.production_time >= next_quarter * k_production / 4.0) {
      const nlohmann::json partial = simulation.result();  // the averaging window so far
      balance_at_quarter.push_back(partial.at("force_balance").get<double>());
      flux_at_quarter.push_back(partial.at("Q").get<double>());
      EXPECT_EQ(simulation.state().size(), n);
      EXPECT_EQ(simulation.state().total_mass(), mass);
      expect_disks_in_channel(simulation.state());
      if (next_quarter == 2) middle = simulation.checkpoint();
      ++next_quarter;
    }
    return true;
  }));
  const nlohmann::json result = simulation.result();
  EXPECT_EQ(result.at("steps").get<std::int64_t>(), 1000000);
  EXPECT_EQ(result.at("status"), "flowing");
  stress::check_result(simulation, 5e-3);
  balance_at_quarter.push_back(result.at("force_balance").get<double>());
  flux_at_quarter.push_back(result.at("Q").get<double>());
  std::cout << "force balance at each quarter:";
  for (const double b : balance_at_quarter) std::cout << " " << b;
  std::cout << "\nQ at each quarter:";
  for (const double q : flux_at_quarter) std::cout << " " << q;
  std::cout << " (+- " << result.at("Q_err").get<double>() << " at the end)\n";
  ASSERT_EQ(balance_at_quarter.size(), 4u);
  for (const double b : balance_at_quarter) EXPECT_LT(b, 5e-3);  // no drift: it holds throughout
  EXPECT_EQ(simulation.state().size(), n);
  EXPECT_EQ(simulation.state().total_mass(), mass);
  expect_disks_in_channel(simulation.state());

  ASSERT_FALSE(middle.empty());
  Simulation resumed = Simulation::restore(scene, middle);
  EXPECT_EQ(resumed.checkpoint(), middle) << "a restored state checkpoints to the same bytes";
  ASSERT_TRUE(resumed.run());
  EXPECT_EQ(physics_of(resumed.result()).dump(), physics_of(result).dump());
}

// This process's resident memory, in KiB (VmRSS of /proc/self/status).
long resident_kib() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

// A run 2.4 times longer than the stored series (40,000 time units against
// k_max_stored_samples = 16,384 samples) keeps its series, its checkpoint and its memory
// bounded, and its Q is the mean of every raw sample of the window: the pair averaging moves
// no window boundary, so the bound costs round-off only. dt = 0.2 (five steps per sample) keeps
// it to 2e5 steps of 20 disks (about 3 s of CPU). Unbounded, the series would grow by 32 bytes
// per time unit, 1.3 MB by the end, in memory and in every checkpoint.
TEST(LongRun, SeriesCheckpointAndMemoryStayBounded) {
  constexpr double k_production = 40000.0;
  const Scene scene = parse_scene_text(R"({"phi0": 0.8, "H": 5, "L": 6, "f": 1e-2, "dt": 0.2, "seed": 3,
                                           "prep_time": 10, "stop": {"rule": "fixed", "time": 40000}})");
  Simulation simulation(scene);
  std::size_t most_samples = 0, first_checkpoint = 0, largest_checkpoint = 0;
  long first_rss = 0, largest_rss = 0;
  double next_probe = 0.0;
  // Q of every raw sample (sample k at production time k): the reference. Allocated and
  // touched before the first memory probe, so it is not counted as the series' growth.
  std::vector<double> raw(static_cast<std::size_t>(k_production) + 1, std::nan(""));
  ASSERT_TRUE(simulation.run([&](const Progress& progress) {
    if (progress.phase != Phase::produce) return true;
    raw.at(static_cast<std::size_t>(std::llround(progress.production_time))) = progress.Q;
    most_samples = std::max(most_samples, simulation.stored_samples());
    if (progress.production_time >= next_probe) {
      next_probe += k_production / 10.0;
      const std::size_t size = simulation.checkpoint().size();
      const long rss = resident_kib();
      if (first_checkpoint == 0) {
        first_checkpoint = size;
        first_rss = rss;
      }
      largest_checkpoint = std::max(largest_checkpoint, size);
      largest_rss = std::max(largest_rss, rss);
      std::cout << "t = " << progress.production_time << ": " << simulation.stored_samples() << " stored samples of "
                << simulation.sample_span() << ", checkpoint " << size << " bytes, resident " << rss << " KiB\n";
    }
    return true;
  }));
  // The last sample ends the run (no hook after it); progress() still reports it.
  raw.back() = simulation.progress().Q;
  const nlohmann::json result = simulation.result();
  ASSERT_EQ(result.at("status"), "flowing");
  for (std::size_t k = 1; k < raw.size(); ++k) ASSERT_FALSE(std::isnan(raw[k])) << "no sample at t = " << k;
  EXPECT_EQ(result.at("window").at("samples").get<std::int64_t>() % simulation.sample_span(), 0);
  EXPECT_EQ(simulation.sample_span(), 4);  // 40,000 samples: halved at 16,384 and at 32,768
  EXPECT_LT(most_samples, Simulation::k_max_stored_samples);
  // Q over the window from the bounded series against the mean of the raw samples in it.
  const double start = result.at("window").at("start_time").get<double>();
  double sum = 0.0;
  std::size_t count = 0;
  for (auto k = static_cast<std::size_t>(std::llround(start)) + 1; k < raw.size(); ++k) {
    sum += raw[k];
    ++count;
  }
  EXPECT_EQ(static_cast<std::int64_t>(count), result.at("window").at("samples").get<std::int64_t>());
  EXPECT_NEAR(result.at("Q").get<double>(), sum / static_cast<double>(count), 1e-12 * std::abs(sum / count));
  // The series adds at most its cap (32 bytes a sample) to the checkpoint; the profile chunks
  // (at most 64 of 7 columns over 5 bins) add a few KB.
  const std::size_t bound =
      first_checkpoint + Simulation::k_max_stored_samples * 32 + std::size_t{64} * (7 * 5 * 8 + 64) + 4096;
  EXPECT_LE(largest_checkpoint, bound) << "unbounded it would reach " << first_checkpoint + std::size_t{40000} * 32;
  // The dashboard's Q(t) is bounded with the series.
  EXPECT_LE(result.at("flux_trace").at("Q").size(), 200u);
  EXPECT_NEAR(result.at("flux_trace").at("t").back().get<double>(), k_production, k_production / 100.0);
  // Memory: at most the series' cap (512 KiB) and allocator slack above the start. (A sanity
  // check: at this length an unbounded series would add 1250 KiB, so the checkpoint bound
  // above is the test that tells bounded from unbounded.)
  // Under AddressSanitizer freed blocks sit in its quarantine, so the resident size grows with
  // every allocation and says nothing about the series; the checkpoint bound still holds.
#if defined(__SANITIZE_ADDRESS__)
  const bool rss_tells = false;
#else
  const bool rss_tells = first_rss > 0;
#endif
  if (rss_tells) {
    EXPECT_LT(largest_rss - first_rss, 2048) << "KiB of growth";
  }
}

// The memory estimate refuses a scene before anything is allocated: 43,014 disks at phi0 =
// 1e-4 need a cell grid over L x H = 1e5 x 5000 of about 3 GB, which once killed a worker
// with std::bad_alloc.
TEST(MemoryBound, TheSparseGiantSceneIsRefusedBeforeAllocating) {
  Scene giant;  // built in code, so parse_scene's own check is not what refuses it here
  giant.phi0 = 1e-4;
  giant.H = 5000;
  giant.L = 100000;
  giant.f = 1e-3;
  EXPECT_EQ(particle_count(giant), 43014);
  const MemoryEstimate estimate = estimate_memory(giant);
  EXPECT_GT(estimate.cell_grid, k_scene_memory_limit);
  const long before = resident_kib();
  try {
    Simulation simulation(giant);
    ADD_FAILURE() << "the simulation was built";
  } catch (const SceneError& error) {
    EXPECT_EQ(error.field(), "L");
    EXPECT_NE(std::string(error.what()).find("more than the limit of 2 GiB"), std::string::npos) << error.what();
  }
  if (before > 0) {
    EXPECT_LT(resident_kib() - before, 10 * 1024) << "KiB allocated before refusing";
  }
}

}  // namespace
}  // namespace jamflow
