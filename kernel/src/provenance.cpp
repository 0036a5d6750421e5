// Build facts: version, compiler and flags baked in by CMake (kernel/CMakeLists.txt); the git
// commit and dirty flag from the file generated at every build (cmake/git_provenance.cmake).
#include "jamflow/provenance.hpp"

#include "jamflow/kernel_path.hpp"
#include "jamflow/physics_version.hpp"

namespace jamflow {

namespace detail {
extern const char* const k_git_commit;
extern const bool k_git_dirty;
}  // namespace detail

const char* version_string() { return JAMFLOW_VERSION; }
const char* git_commit() { return detail::k_git_commit; }
bool git_dirty() { return detail::k_git_dirty; }

nlohmann::json provenance_json(const Scene& scene) {
  return {{"version", JAMFLOW_VERSION},
          {"physics_version", scene.physics_version},
          {"git_commit", detail::k_git_commit},
          {"git_dirty", detail::k_git_dirty},
          {"compiler", std::string("g++ ") + __VERSION__},
          {"flags", JAMFLOW_COMPILER_FLAGS},
          {"build_type", JAMFLOW_BUILD_TYPE},
          {"kernel_path", kernel_path_name(kernel_path())},
          {"seed", scene.seed},
          {"scene_hash", scene_hash(scene)}};
}

}  // namespace jamflow
