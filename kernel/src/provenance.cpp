// Build facts baked in by CMake (see kernel/CMakeLists.txt).
#include "jamflow/provenance.hpp"

#include "jamflow/kernel_path.hpp"

namespace jamflow {

const char* version_string() { return JAMFLOW_VERSION; }

nlohmann::json provenance_json(const Scene& scene) {
  return {{"version", JAMFLOW_VERSION},
          {"git_commit", JAMFLOW_GIT_COMMIT},
          {"compiler", std::string("g++ ") + __VERSION__},
          {"flags", JAMFLOW_COMPILER_FLAGS},
          {"build_type", JAMFLOW_BUILD_TYPE},
          {"kernel_path", kernel_path_name(kernel_path())},
          {"seed", scene.seed},
          {"scene_hash", scene_hash(scene)}};
}

}  // namespace jamflow
