# jamflow-server: the HTTP API over the job store and the analysis (docs/api.md).
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(CLI11 REQUIRED)
add_library(jamflow_server_lib STATIC
  src/sweep_request.cpp
  src/job_points.cpp
  src/fc_search.cpp
  src/views.cpp
  src/request_guard.cpp
  src/guarded_listener.cpp
  src/api_server.cpp
  src/cli.cpp
)
target_include_directories(jamflow_server_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The kernel is linked for parse_scene/canonical_text only (validation of every scene).
target_link_libraries(jamflow_server_lib
  PUBLIC jamflow_store jamflow_analysis nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE jamflow_kernel jamflow_common PkgConfig::HTTPLIB CLI11::CLI11)
add_executable(jamflow-server main.cpp)
target_link_libraries(jamflow-server PRIVATE jamflow_server_lib)
