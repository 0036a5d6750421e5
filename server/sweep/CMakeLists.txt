# A sweep as the server holds it: the request's validation and expansion into scenes (the
# kernel's parse_scene checks each), and its jobs in the store as analysis-ready points. No
# HTTP: the API, the f_c search's driver and the benchmarks read sweeps through it.
add_library(jamflow_sweep STATIC
  src/sweep_request.cpp
  src/job_points.cpp
  src/pressure_source.cpp
  src/continuum_inputs.cpp
)
target_include_directories(jamflow_sweep PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jamflow_sweep
  PUBLIC jamflow_store jamflow_analysis jamflow_search_design nlohmann_json::nlohmann_json
  PUBLIC jamflow_kernel)
