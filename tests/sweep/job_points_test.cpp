// server/sweep's job points: a stored job as the analysis reads it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"
#include "jamflow/sweep/job_points.hpp"

namespace {

using nlohmann::json;
namespace js = jamflow::sweep;

jamflow::store::JobInfo job_with(const json& scene, const json& result) {
  jamflow::store::JobInfo job;
  job.id = 7;
  job.state = jamflow::store::JobState::done;
  job.scene_json = scene.dump();
  if (!result.is_null()) job.result_json = result.dump();
  return job;
}

TEST(JobPoints, AStoredResultGivesItsSideAndPressure) {
  const json scene = {{"phi0", 0.85}, {"H", 50},          {"f", 4e-5},
                      {"seed", 9},    {"max_time", 3000}, {"stop", {{"rule", "classify"}}}};
  const json result = {{"status", "flowing"},
                       {"stop_reason", "classified"},
                       {"Q", 0.5},
                       {"production_time", 120.0},
                       {"relaxed", {{"plate_pressure", 0.0127}}}};
  const js::JobPoint p = js::to_point(job_with(scene, result));
  EXPECT_EQ(p.seed, 9u);
  EXPECT_DOUBLE_EQ(p.max_time, 3000.0);
  EXPECT_EQ(p.stop_rule, "classify");
  EXPECT_TRUE(p.classified());
  EXPECT_TRUE(p.answered());
  EXPECT_TRUE(p.above_threshold(0.25));  // Q_th = 1e-4 H^2 at H = 50
  ASSERT_TRUE(p.Pi);
  EXPECT_DOUBLE_EQ(*p.Pi, 0.0127);
  // A jammed run is below whatever its window's mean Q says.
  const js::JobPoint jammed = js::to_point(job_with(scene, {{"status", "jammed"}, {"Q", 0.5}}));
  EXPECT_FALSE(jammed.above_threshold(0.25));
}

TEST(JobPoints, AFieldTheSceneLeavesOutTakesTheKernelsDefault) {
  const js::JobPoint p = js::to_point(job_with({{"phi0", 0.85}, {"H", 50}, {"f", 4e-5}}, nullptr));
  const jamflow::Scene defaults;
  EXPECT_DOUBLE_EQ(p.max_time, defaults.max_time);
  EXPECT_EQ(p.stop_rule, jamflow::canonical_json(defaults).at("stop").at("rule").get<std::string>());
  EXPECT_FALSE(p.has_result);
  EXPECT_FALSE(p.answered());
}

}  // namespace
