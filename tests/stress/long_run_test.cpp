// A long run: 1e6 steps on a small scene (N = 46) in a disordered flow (Q = 0.13, fluctuating;
// a faster flow of this scene is an ordered plug). The plates keep balancing the body force
// over the whole run (checked on the averaging window at each quarter), no mass is lost or
// created, no disk leaves the channel, and a checkpoint taken in the middle restores into a
// run whose result is bit-identical to the uninterrupted one.
#include <cmath>
#include <iostream>
#include <optional>
#include <vector>

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace jamflow
