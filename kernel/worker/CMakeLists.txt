# The worker executable: `run` (one scene standalone) and `export`; `work` serves the queue.
find_package(CLI11 REQUIRED)
add_library(jamflow_worker_lib STATIC
  worker_cli.cpp
  run_command.cpp
  progress_line.cpp
  shutdown_signal.cpp
  work_command_stub.cpp
)
target_include_directories(jamflow_worker_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jamflow_worker_lib PUBLIC jamflow_kernel CLI11::CLI11)
add_executable(jamflow-worker main.cpp)
target_link_libraries(jamflow-worker PRIVATE jamflow_worker_lib)
