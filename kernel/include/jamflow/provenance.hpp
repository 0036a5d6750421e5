// Provenance of a result: which build of which code made it, from which scene.
#pragma once

#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"

namespace jamflow {

const char* version_string();
// The commit the build was made from, taken at build time ("unknown" outside git), and
// whether tracked files differed from it then (true also when git was not available).
const char* git_commit();
bool git_dirty();
// {version, physics_version, git_commit, git_dirty, compiler, flags, build_type, kernel_path, seed, scene_hash}
nlohmann::json provenance_json(const Scene& scene);

}  // namespace jamflow
