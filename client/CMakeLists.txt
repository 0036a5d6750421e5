# The `jamflow` CLI: speaks only HTTP to jamflow-server; of project code it links only common/
# (the token file reader).
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_library(jamflow_client_lib STATIC
  api_client.cpp
  cli.cpp
  continuum_output.cpp
  plots.cpp
  progress.cpp
  report.cpp
  slurm_launcher.cpp
  svg_plot.cpp
  sweep_request.cpp
  table.cpp
  watch.cpp
)
target_include_directories(jamflow_client_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jamflow_client_lib PUBLIC nlohmann_json::nlohmann_json CLI11::CLI11
                      PkgConfig::HTTPLIB Threads::Threads PRIVATE jamflow_common)

add_executable(jamflow main.cpp)
target_link_libraries(jamflow PRIVATE jamflow_client_lib)
