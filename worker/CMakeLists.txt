# The worker executable: `run` (one scene standalone), `export`, and `work` (serves the job queue).
find_package(CLI11 REQUIRED)
add_library(jamflow_worker_lib STATIC
  worker_cli.cpp
  run_command.cpp
  progress_line.cpp
  shutdown_signal.cpp
)
target_include_directories(jamflow_worker_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jamflow_worker_lib PUBLIC jamflow_kernel CLI11::CLI11)
# The `work` verb needs the job store; a kernel-only build (JAMFLOW_KERNEL_ONLY) has a stub
# that says so.
if(TARGET jamflow_store)
  target_sources(jamflow_worker_lib PRIVATE work_command.cpp)
  target_link_libraries(jamflow_worker_lib PUBLIC jamflow_store)
else()
  target_sources(jamflow_worker_lib PRIVATE work_command_stub.cpp)
endif()
add_executable(jamflow-worker main.cpp)
target_link_libraries(jamflow-worker PRIVATE jamflow_worker_lib)
