// Checks a worker's result against schema/result.schema.json (embedded at build time) before the
// store keeps it, so that what the dashboard and the analysis read has the types they expect.
// The subset of JSON Schema that file uses: type, enum, const, required, properties, items,
// minimum/maximum (and their exclusive forms), $ref to #/$defs/...; a $ref to another file (the
// result's scene, scene.schema.json) asks for an object (the scene is the job's own, which the
// kernel validated at submission).
#pragma once

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

namespace jamflow::http {

struct SchemaViolation {
  std::string field;    // "result.Q", "result.velocity_profile.z[1]"
  std::string message;  // what was wrong and what is allowed
};

// nullopt when `result` conforms; else the first violation found.
std::optional<SchemaViolation> check_result(const nlohmann::json& result);

}  // namespace jamflow::http
