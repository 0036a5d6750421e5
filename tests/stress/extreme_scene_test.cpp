// Extreme scenes at the edges of what the validator accepts: each gives a result that holds,
// a run reported unstable, or a refusal naming the field; never a crash, a hang or a NaN.
#include <cctype>
#include <chrono>
#include <iostream>
#include <string>

#include <gtest/gtest.h>

#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "stress_checks.hpp"

namespace jamflow {
namespace {

// Runs a scene that the validator must accept, with a wall-clock guard against hangs: the
// hook (called about once per unit of simulated time) pauses the run after `wall_limit_s`.
std::string run_accepted(const std::string& text, double balance_tolerance = 0.02, double wall_limit_s = 60.0) {
  Scene scene;
  try {
    scene = parse_scene_text(text);
  } catch (const SceneError& error) {
    ADD_FAILURE() << "refused " << text << ": " << error.field() << ": " << error.what();
    return "refused";
  }
  Simulation simulation(scene);
  const auto start = std::chrono::steady_clock::now();
  const bool finished = simulation.run([&](const Progress&) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() < wall_limit_s;
  });
  EXPECT_TRUE(finished) << "did not finish within " << wall_limit_s << " s: " << text;
  if (!finished) return "hung";
  std::string status = stress::check_result(simulation, balance_tolerance);
  const nlohmann::json result = simulation.result();
  std::cout << text << "\n  -> " << status << " (" << result.at("stop_reason").get<std::string>() << "), N "
            << result.at("N") << ", Q " << result.at("Q").dump() << ", plate_pressure "
            << result.at("plate_pressure").dump()
            << (status == "unstable" ? ", " + result.at("reason").get<std::string>() : std::string()) << "\n";
  return status;
}

// A scene the validator must refuse, naming `field` and saying what is allowed.
void expect_refused(const std::string& text, const std::string& field) {
  try {
    parse_scene_text(text);
    ADD_FAILURE() << "accepted " << text;
  } catch (const SceneError& error) {
    EXPECT_EQ(error.field(), field) << error.what();
    const std::string message = error.what();
    EXPECT_FALSE(message.empty());
    EXPECT_TRUE(std::islower(static_cast<unsigned char>(message[0])) || message.rfind(field, 0) == 0) << message;
    std::cout << text << "\n  -> refused: " << field << ": " << message << "\n";
  }
}

TEST(ExtremeScene, DensestPackingAllowed) {
  run_accepted(R"({"phi0": 0.95, "H": 5, "L": 6, "f": 1e-3, "stop": {"rule": "fixed", "time": 300}})");
  run_accepted(R"({"phi0": 0.95, "H": 5, "L": 6, "f": 0, "prep_time": 0})");
  run_accepted(R"({"phi0": 0.95, "H": 5, "L": 6, "f": 1e-3, "size_ratio": 3, "stop": {"rule": "fixed", "time": 300}})");
}

TEST(ExtremeScene, LargeForces) {
  // f = 1 is a thousand times the critical force: the flow is fast, and either holds its momentum
  // balance or is reported unstable (a disk moving more than 0.25 d0 in a step).
  run_accepted(R"({"phi0": 0.85, "H": 6, "L": 6, "f": 1, "stop": {"rule": "fixed", "time": 300}})");
  run_accepted(R"({"phi0": 0.95, "H": 5, "L": 6, "f": 10, "stop": {"rule": "fixed", "time": 300}})");
}

TEST(ExtremeScene, NarrowestChannel) {
  run_accepted(R"({"phi0": 0.85, "H": 5, "L": 3, "f": 1e-2, "stop": {"rule": "fixed", "time": 500}})");
  run_accepted(R"({"phi0": 0.85, "H": 5, "L": 6, "f": 1e-2})");
}

TEST(ExtremeScene, PeriodShorterThanTwoLargeDiametersIsRefused) {
  expect_refused(R"({"phi0": 0.85, "H": 5, "L": 2, "f": 1e-2})", "L");
  expect_refused(R"({"phi0": 0.85, "H": 5, "L": 3, "size_ratio": 2, "f": 1e-2})", "L");
  expect_refused(R"({"phi0": 0.85, "H": 5, "L": 5, "size_ratio": 3, "f": 1e-2})", "L");
}

TEST(ExtremeScene, TinyPackingFraction) {
  expect_refused(R"({"phi0": 1e-9, "H": 5, "L": 6, "f": 1e-2})", "phi0");
  expect_refused(R"({"phi0": 4.9e-324, "H": 5, "L": 6, "f": 0})", "phi0");
  // Two disks: with no plate contact they fall freely along x until a step is too long, and
  // that is reported, not returned as a flux.
  run_accepted(R"({"phi0": 0.08, "H": 5, "L": 6, "f": 1e-2})");
  run_accepted(R"({"phi0": 0.08, "H": 5, "L": 6, "f": 0, "max_time": 10000})");
}

TEST(ExtremeScene, NoForceAtAll) {
  EXPECT_EQ(run_accepted(R"({"phi0": 0.85, "H": 6, "L": 6, "f": 0})"), "jammed");
  EXPECT_EQ(run_accepted(R"({"phi0": 0.85, "H": 6, "L": 6, "f": 0, "prep_time": 0, "prep_force": 0})"), "jammed");
  // Below jamming a loose packing keeps rattling only while its preparation flow decays.
  run_accepted(R"({"phi0": 0.5, "H": 6, "L": 6, "f": 0, "max_time": 2000})");
}

TEST(ExtremeScene, DampingAtTheEdges) {
  // No dissipation at all: the body force pumps energy in without bound, which must end in an
  // unstable report or the max_time cap, never in NaN.
  run_accepted(R"({"phi0": 0.85, "H": 6, "L": 6, "f": 1e-2, "eta": 0, "max_time": 2000})");
  run_accepted(R"({"phi0": 0.85, "H": 6, "L": 6, "f": 0, "eta": 0, "max_time": 500})");
  // The strongest damping the validator allows at the default dt.
  run_accepted(R"({"phi0": 0.85, "H": 6, "L": 6, "f": 1e-2, "eta": 10, "stop": {"rule": "fixed", "time": 500}})");
  // An explicit dashpot step needs dt eta < 2 m_eff = 1 for two small disks: refused.
  expect_refused(R"({"phi0": 0.85, "H": 6, "L": 6, "f": 1e-2, "eta": 100})", "dt");
}

}  // namespace
}  // namespace jamflow
