# The DEM kernel: depends on no other project code (see ARCHITECTURE.md).
add_library(jamflow_kernel STATIC
  src/hash.cpp
  src/scene.cpp
  src/state.cpp
  src/neighbor_list.cpp
  src/forces.cpp
  src/integrator.cpp
  src/fire.cpp
  src/observables.cpp
  src/stop_rules.cpp
  src/checkpoint.cpp
  src/simulation.cpp
  src/provenance.cpp
  src/export.cpp
)
target_include_directories(jamflow_kernel PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jamflow_kernel PUBLIC nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
set_source_files_properties(src/provenance.cpp PROPERTIES COMPILE_DEFINITIONS
  "JAMFLOW_VERSION=\"${PROJECT_VERSION}\";JAMFLOW_GIT_COMMIT=\"${JAMFLOW_GIT_COMMIT}\";JAMFLOW_COMPILER_FLAGS=\"${JAMFLOW_COMPILER_FLAGS}\";JAMFLOW_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\"")
# The pair loop gains from 8-wide vectors where the CPU has them (measured in docs/performance.md).
if(JAMFLOW_NATIVE AND NOT JAMFLOW_SANITIZE)
  set_source_files_properties(src/forces.cpp PROPERTIES COMPILE_OPTIONS "-mprefer-vector-width=512")
endif()
