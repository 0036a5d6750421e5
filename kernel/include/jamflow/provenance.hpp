// Provenance of a result: which build of which code made it, from which scene.
#pragma once

#include <nlohmann/json.hpp>

#include "jamflow/scene.hpp"

namespace jamflow {

const char* version_string();
// {version, git_commit, compiler, flags, build_type, kernel_path, seed, scene_hash}
nlohmann::json provenance_json(const Scene& scene);

}  // namespace jamflow
