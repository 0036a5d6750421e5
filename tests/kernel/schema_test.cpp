// The JSON schemas in schema/ say what the code does: the scene's keys are the validator's,
// and every required result field is present in a real result.
#include <fstream>

#include <gtest/gtest.h>

#include "jamflow/simulation.hpp"

namespace jamflow {
namespace {

nlohmann::json load_schema(const std::string& name) {
  std::ifstream in(std::string(JAMFLOW_SOURCE_DIR) + "/schema/" + name);
  EXPECT_TRUE(in) << name;
  return nlohmann::json::parse(in);
}

TEST(Schema, SceneSchemaListsExactlyTheValidatorsFields) {
  const nlohmann::json schema = load_schema("scene.schema.json");
  // profile_every not at its default, so that the canonical form holds it.
  const Scene scene = parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 0, "profile_every": 1})");
  nlohmann::json canonical = canonical_json(scene);
  canonical["threads"] = scene.threads;
  for (const auto& item : canonical.items()) {
    EXPECT_TRUE(schema.at("properties").contains(item.key())) << item.key() << " missing from scene.schema.json";
  }
  for (const auto& item : schema.at("properties").items()) {
    if (item.key() == "accuracy") {  // a shorthand that sets defaults; not kept in the canonical form
      EXPECT_NO_THROW(parse_scene_text(R"({"phi0": 0.85, "H": 20, "f": 0, "accuracy": "fast"})"));
      continue;
    }
    EXPECT_TRUE(canonical.contains(item.key())) << item.key() << " in the schema but not in the scene";
  }
  EXPECT_DOUBLE_EQ(schema.at("properties").at("dt").at("maximum").get<double>(), SceneLimits::dt_max);
  EXPECT_DOUBLE_EQ(schema.at("properties").at("phi0").at("maximum").get<double>(), SceneLimits::phi0_max);
  EXPECT_DOUBLE_EQ(schema.at("properties").at("H").at("minimum").get<double>(), SceneLimits::H_min);
}

TEST(Schema, ResultHasEveryRequiredField) {
  const nlohmann::json schema = load_schema("result.schema.json");
  Simulation simulation(parse_scene_text(
      R"({"phi0": 0.85, "H": 6, "L": 6, "f": 1e-3, "prep_time": 5, "stop": {"rule": "fixed", "time": 20}})"));
  ASSERT_TRUE(simulation.run());
  const nlohmann::json result = simulation.result();
  for (const auto& key : schema.at("required")) EXPECT_TRUE(result.contains(key.get<std::string>())) << key;
  for (const auto& item : result.items()) {
    EXPECT_TRUE(schema.at("properties").contains(item.key()))
        << item.key() << " is not documented in result.schema.json";
  }
}

}  // namespace
}  // namespace jamflow
