# The DEM kernel: depends on no other project code (see ARCHITECTURE.md).
# Stop rules: each src/stop_rule_<name>.cpp defines jamflow::stop_rules::parse_<name>, and the
# table (stop_rule_table.cpp) lists every such file through the generated stop_rule_names.inc,
# so that a new rule is its own file and its test (CONFIGURE_DEPENDS re-globs at build time).
file(GLOB jamflow_stop_rule_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/stop_rule_*.cpp)
list(FILTER jamflow_stop_rule_sources EXCLUDE REGEX "/stop_rule_table\\.cpp$")
set(jamflow_stop_rule_rows "")
foreach(source IN LISTS jamflow_stop_rule_sources)
  get_filename_component(stem ${source} NAME_WE)
  string(REGEX REPLACE "^stop_rule_" "" rule ${stem})
  string(APPEND jamflow_stop_rule_rows "JAMFLOW_STOP_RULE(${rule})\n")
endforeach()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/stop_rule_names.inc CONTENT "${jamflow_stop_rule_rows}")
add_library(jamflow_kernel STATIC
  src/hash.cpp
  src/scene.cpp
  src/scene_fields.cpp
  src/stop_rule_table.cpp
  ${jamflow_stop_rule_sources}
  src/state.cpp
  src/neighbor_list.cpp
  src/forces.cpp
  src/integrator.cpp
  src/fire.cpp
  src/observables.cpp
  src/stop_rules.cpp
  src/checkpoint.cpp
  src/simulation.cpp
  src/relaxation_phase.cpp
  src/flow_phases.cpp
  src/result_document.cpp
  src/checkpoint_fields.cpp
  src/provenance.cpp
  src/export.cpp
  src/kernel_path.cpp
  src/memory_estimate.cpp
  ${CMAKE_CURRENT_BINARY_DIR}/generated/git_provenance.cpp
)
# The commit and dirty flag, re-read at every build; the file changes only when they do.
add_custom_target(jamflow_git_provenance
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/git_provenance.cpp
          -P ${CMAKE_SOURCE_DIR}/cmake/git_provenance.cmake
  BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/generated/git_provenance.cpp
  COMMENT "git commit and dirty flag for the provenance"
  VERBATIM)
add_dependencies(jamflow_kernel jamflow_git_provenance)
find_package(PkgConfig REQUIRED)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
target_include_directories(jamflow_kernel PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)  # stop_rule_names.inc
target_link_libraries(jamflow_kernel PUBLIC nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX PRIVATE PkgConfig::XXHASH)
set_source_files_properties(src/provenance.cpp PROPERTIES COMPILE_DEFINITIONS
  "JAMFLOW_VERSION=\"${PROJECT_VERSION}\";JAMFLOW_COMPILER_FLAGS=\"${JAMFLOW_COMPILER_FLAGS}\";JAMFLOW_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\"")

# The step kernels (pair loop, slot sums, half-steps), compiled once per instruction-set path;
# kernel_path.cpp picks the best one the CPU runs at the first step. A JAMFLOW_NATIVE build
# has one path, for the build machine. The pair loop gains from 8-wide vectors where the CPU
# has them (measured in docs/performance.md).
function(jamflow_step_kernels path)
  add_library(jamflow_step_kernels_${path} OBJECT src/step_kernels.cpp)
  target_compile_options(jamflow_step_kernels_${path} PRIVATE ${ARGN})
  target_compile_definitions(jamflow_step_kernels_${path} PRIVATE
    JAMFLOW_STEP_KERNELS=${path}_kernels JAMFLOW_STEP_KERNELS_PATH="${path}")
  target_link_libraries(jamflow_step_kernels_${path} PRIVATE OpenMP::OpenMP_CXX)
  # contact_law.hpp only: the law the paths inline (step_kernels.hpp says why nothing else).
  target_include_directories(jamflow_step_kernels_${path} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(jamflow_kernel PRIVATE jamflow_step_kernels_${path})
  string(TOUPPER ${path} _path_upper)
  target_compile_definitions(jamflow_kernel PRIVATE JAMFLOW_STEP_KERNELS_${_path_upper})
  set_property(GLOBAL APPEND PROPERTY JAMFLOW_STEP_KERNEL_PATHS ${path})
endfunction()
if(JAMFLOW_NATIVE AND NOT JAMFLOW_SANITIZE)
  jamflow_step_kernels(native -march=native -mprefer-vector-width=512)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  jamflow_step_kernels(generic)
  jamflow_step_kernels(avx2 -march=x86-64-v3)
  jamflow_step_kernels(avx512 -march=x86-64-v4 -mprefer-vector-width=512)
else()
  jamflow_step_kernels(generic)
endif()
