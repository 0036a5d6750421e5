// dt raised step by step up to 2.0, past the validator's bound (the Scene struct is built
// directly): up to the bound every run either returns a result whose force balance holds or
// is reported unstable; beyond it, the smallest dt reported unstable and the smallest that
// is silently wrong (neither) are printed, and both must lie beyond the bound.
// docs/accuracy.md states the thresholds measured on the benchmark scenes.
#include <iostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "jamflow/scene.hpp"
#include "jamflow/simulation.hpp"
#include "stress_checks.hpp"

namespace jamflow {
namespace {

const std::vector<double> k_ladder = {0.0125, 0.025, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5,
                                      0.6,    0.7,   0.8,  1.0, 1.2,  1.4, 1.7, 2.0};

struct Climb {
  double first_unstable = 0.0;  // smallest dt reported unstable (0 if none)
  double first_wrong = 0.0;     // smallest dt whose result neither holds nor says unstable
};

// Runs the scene at every dt of the ladder. Up to the validator's bound every run must hold or
// be reported unstable; beyond it the runs that do neither are counted and printed.
Climb climb(const std::string& scene_text, double balance_tolerance) {
  Climb out;
  for (const double dt : k_ladder) {
    Scene scene = parse_scene_text(scene_text);
    scene.dt = dt;  // beyond SceneLimits::dt_max on purpose: the struct is not validated
    Simulation simulation(scene);
    EXPECT_TRUE(simulation.run()) << "dt = " << dt;
    std::string why;
    const std::string verdict = stress::verdict(simulation, balance_tolerance, &why);
    const nlohmann::json result = simulation.result();
    std::cout << "dt " << dt << ": " << result.at("status").get<std::string>() << " ("
              << result.at("stop_reason").get<std::string>() << "), " << verdict;
    if (verdict == "unstable") std::cout << ": " << result.at("reason").get<std::string>();
    if (verdict == "wrong") std::cout << ": " << why;
    std::cout << "\n";
    if (result.at("status") != "unstable") stress::expect_all_finite(result);
    if (dt <= SceneLimits::dt_max) {
      EXPECT_NE(verdict, "wrong") << "dt = " << dt << ": " << why;
    }
    if (verdict == "unstable" && out.first_unstable == 0.0) out.first_unstable = dt;
    if (verdict == "wrong" && out.first_wrong == 0.0) out.first_wrong = dt;
  }
  std::cout << "smallest dt reported unstable: " << out.first_unstable
            << "; smallest dt silently wrong: " << out.first_wrong << "\n";
  return out;
}

TEST(DtLadder, FlowingSceneHoldsOrIsReportedUnstable) {
  const Climb climb_result = climb(R"({"phi0": 0.85, "H": 6, "L": 6, "f": 1e-2, "seed": 1, "prep_time": 50,
                                       "stop": {"rule": "fixed", "time": 1000}})",
                                   0.02);
  // The blow-up is caught, and not before the validator's bound.
  EXPECT_GT(climb_result.first_unstable, SceneLimits::dt_max);
  EXPECT_TRUE(climb_result.first_wrong == 0.0 || climb_result.first_wrong > SceneLimits::dt_max);
}

TEST(DtLadder, DensePackingHoldsOrIsReportedUnstable) {
  const Climb climb_result = climb(R"({"phi0": 0.9, "H": 6, "L": 6, "f": 2e-3, "seed": 2, "prep_time": 50,
                                       "stop": {"rule": "fixed", "time": 1000}})",
                                   0.02);
  EXPECT_GT(climb_result.first_unstable, SceneLimits::dt_max);
  EXPECT_TRUE(climb_result.first_wrong == 0.0 || climb_result.first_wrong > SceneLimits::dt_max);
}

TEST(DtLadder, ValidatorRefusesBeyondTheBoundAndSaysWhy) {
  const std::string base = R"({"phi0": 0.85, "H": 6, "L": 6, "f": 1e-2, "dt": )";
  EXPECT_NO_THROW(parse_scene_text(base + std::to_string(SceneLimits::dt_max) + "}"));
  for (const char* dt : {"0.25", "0.5", "2.0", "1e9"}) {
    try {
      parse_scene_text(base + dt + "}");
      ADD_FAILURE() << "dt = " << dt << " accepted";
    } catch (const SceneError& error) {
      EXPECT_EQ(error.field(), "dt");
      const std::string message = error.what();
      EXPECT_EQ(message.rfind("dt must be in (0, ", 0), 0u) << message;
      EXPECT_NE(message.find("docs/accuracy.md"), std::string::npos) << message;
    }
  }
}

}  // namespace
}  // namespace jamflow
