// The physics-version guard: the kernel's output on three reference scenes, pinned for this
// k_physics_version. A change that moves it beyond round-off must bump k_physics_version
// (kernel/include/jamflow/physics_version.hpp) and re-pin the values below in the same commit
// (run the test: a failure prints the new values with 17 digits).
//
// Tolerance. Two builds of the same physics differ in the last bits: summation order, SIMD
// width, FMA contraction, the rebuild schedule of the neighbour list. On these scenes such
// differences stay at 1e-15 relative after the whole protocol (measured below by changing the
// skin, which reorders every pair sum: 1e-16 to 2e-15). The guard allows 1e-8 relative, seven
// orders above that. A physics change moves the values far more: eta changed by 1e-4
// (relative) moves Q by 1.5e-5 relative, 1500 times the tolerance (checked below), and dt 0.05
// -> 0.049 moves Q by 1.5e-2. A value near zero (Q of a jammed run is a residual of 1e-5) is
// compared on the scale of its natural unit instead (Q_threshold = 1e-4 H^2).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "jamflow/physics_version.hpp"
#include "jamflow/simulation.hpp"
#include "test_scenes.hpp"

namespace jamflow {
namespace {

constexpr double k_tolerance = 1e-8;

// The protocol's end products: relaxation, preparation flow, production, stop decision.
struct Fingerprint {
  double relaxed_plate_pressure, Q, plate_pressure, virial_pressure, force_balance, mean_z_squared;
  std::int64_t N, steps;
};

Fingerprint run_reference(const Scene& scene) {
  Simulation simulation(scene);
  simulation.run();
  const nlohmann::json result = simulation.result();
  const State& state = simulation.state();
  double z2 = 0.0;
  for (std::size_t i = 0; i < state.size(); ++i) z2 += state.z[i] * state.z[i];
  auto number = [](const nlohmann::json& value) { return value.is_number() ? value.get<double>() : std::nan(""); };
  return {number(result["relaxed"]["plate_pressure"]),
          number(result["Q"]),
          number(result["plate_pressure"]),
          number(result["virial_pressure"]),
          number(result["force_balance"]),
          z2 / static_cast<double>(state.size()),
          result["N"].get<std::int64_t>(),
          result["steps"].get<std::int64_t>()};
}

std::string describe(const Fingerprint& f) {
  char text[512];
  std::snprintf(
      text, sizeof text,
      "{%.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %lld, %lld} (relaxed P, Q, P, virial, balance, <z^2>, N, steps)",
      f.relaxed_plate_pressure, f.Q, f.plate_pressure, f.virial_pressure, f.force_balance, f.mean_z_squared,
      static_cast<long long>(f.N), static_cast<long long>(f.steps));
  return text;
}

// Largest relative difference over the compared numbers (Q on the scale max(|Q|, Q_threshold)).
double worst_difference(const Fingerprint& a, const Fingerprint& b, double H) {
  auto relative = [](double x, double y, double scale) {
    if (std::isnan(x) && std::isnan(y)) return 0.0;
    return std::abs(x - y) / std::max({std::abs(x), std::abs(y), scale});
  };
  const double q_scale = 1e-4 * H * H;
  return std::max(
      {relative(a.relaxed_plate_pressure, b.relaxed_plate_pressure, 0.0), relative(a.Q, b.Q, q_scale),
       relative(a.plate_pressure, b.plate_pressure, 0.0), relative(a.virial_pressure, b.virial_pressure, 0.0),
       relative(a.force_balance, b.force_balance, 1e-3), relative(a.mean_z_squared, b.mean_z_squared, 0.0)});
}

void expect_pinned(const Scene& scene, const Fingerprint& pinned) {
  const Fingerprint now = run_reference(scene);
  const std::string message =
      "the kernel's output on a reference scene changed beyond round-off: bump k_physics_version "
      "(now " +
      std::to_string(k_physics_version) + ") and pin the new values: " + describe(now);
  EXPECT_EQ(now.N, pinned.N) << message;
  EXPECT_EQ(now.steps, pinned.steps) << message;
  EXPECT_LE(worst_difference(now, pinned, scene.H), k_tolerance) << message;
}

// 92 disks flowing at f = 5e-3; fixed production time 20 after 10 of preparation.
Scene flowing_scene() {
  return testing::scene_from(
      R"({"phi0": 0.84, "H": 8, "L": 16, "f": 5e-3, "seed": 7, "prep_time": 10, "stop": {"rule": "fixed", "time": 20}})");
}
// 50 disks under the default steady rule (stops at t = 384 by the rule, not by a fixed time).
Scene steady_scene() {
  return testing::scene_from(R"({"phi0": 0.8, "H": 6, "L": 12, "f": 5e-3, "seed": 3, "prep_time": 10})");
}
// 54 disks at f = 0: the jammed rule stops the run.
Scene jammed_scene() {
  return testing::scene_from(R"({"phi0": 0.86, "H": 6, "L": 12, "f": 0, "seed": 3, "prep_time": 10})");
}

// Pinned with k_physics_version = 1 (commit f05c1d8's kernel); unchanged by 2 (these runs
// store fewer samples than the series cap); 3 re-pinned the virial pressure only (sampled with
// the profiles, every 4th sample): every other value is version 1's.
TEST(PhysicsGuard, FlowingReferenceSceneMatchesThisPhysicsVersion) {
  ASSERT_EQ(k_physics_version, 3) << "a bump must re-pin these values";
  expect_pinned(flowing_scene(), {0.063030836047372363, 0.57135629528433829, 0.065379937692348095, 0.060669390649735346,
                                  0.50293815664319175, 4.2325801762577031, 92, 600});
}

TEST(PhysicsGuard, SteadyRuleReferenceSceneMatchesThisPhysicsVersion) {
  ASSERT_EQ(k_physics_version, 3) << "a bump must re-pin these values";
  expect_pinned(steady_scene(), {0.070137580176564351, 1.0384806819171051, 0.067182891497686317, 0.062180604098337318,
                                 0.0051864362100416291, 2.0456224717322771, 50, 7880});
}

TEST(PhysicsGuard, JammedReferenceSceneMatchesThisPhysicsVersion) {
  ASSERT_EQ(k_physics_version, 3) << "a bump must re-pin these values";
  expect_pinned(jammed_scene(), {0.089126877773568425, -6.4811054133610721e-05, 0.089124441603739155,
                                 0.10283667568281155, std::nan(""), 2.3248826815185528, 54, 4420});
}

// The tolerance absorbs round-off: another skin reorders every pair sum and the rebuilds.
TEST(PhysicsGuard, AnotherSummationOrderStaysWithinTheTolerance) {
  Scene reordered = flowing_scene();
  reordered.neighbor_skin = 0.5;
  const double difference = worst_difference(run_reference(flowing_scene()), run_reference(reordered), 8.0);
  EXPECT_LE(difference, k_tolerance / 1000.0) << "round-off is no longer far below the guard's tolerance";
}

// ... and does not absorb physics: a 1e-4 change of the dashpot moves the output 100 times past it.
TEST(PhysicsGuard, ASmallPhysicsChangeExceedsTheTolerance) {
  Scene changed = flowing_scene();
  changed.eta *= 1.0 + 1e-4;
  const double difference = worst_difference(run_reference(flowing_scene()), run_reference(changed), 8.0);
  EXPECT_GT(difference, 100.0 * k_tolerance);
}

}  // namespace
}  // namespace jamflow
