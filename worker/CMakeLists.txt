# The worker executable: `run` (one scene standalone), `export`, and `work` (serves the job queue).
find_package(CLI11 REQUIRED)
add_library(jamflow_worker_lib STATIC
  worker_cli.cpp
  run_command.cpp
  output_target.cpp
  progress_line.cpp
  shutdown_signal.cpp
)
target_include_directories(jamflow_worker_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(jamflow_worker_lib PUBLIC jamflow_kernel jamflow_common CLI11::CLI11)
# The `work` verb serves a JobQueue (queue/job_queue.hpp): the local SQLite store or the
# server's lease API over HTTP. A kernel-only build (JAMFLOW_KERNEL_ONLY) has a stub that says so.
if(TARGET jamflow_store)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(WORKER_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  # The interface and its two implementations; the worker loop sees only the interface.
  add_library(jamflow_job_queue STATIC queue/sqlite_queue.cpp queue/http_queue.cpp)
  target_include_directories(jamflow_job_queue PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(jamflow_job_queue PUBLIC jamflow_kernel jamflow_common PRIVATE jamflow_store PkgConfig::WORKER_HTTPLIB
    nlohmann_json::nlohmann_json Threads::Threads)
  target_sources(jamflow_worker_lib PRIVATE work_command.cpp core_share.cpp lease_keeper.cpp result_spool.cpp backoff.cpp
    log_line.cpp environment_fault.cpp)
  target_link_libraries(jamflow_worker_lib PUBLIC jamflow_job_queue Threads::Threads)
else()
  target_sources(jamflow_worker_lib PRIVATE work_command_stub.cpp)
endif()
add_executable(jamflow-worker main.cpp openmp_wait_default.cpp)
target_link_libraries(jamflow-worker PRIVATE jamflow_worker_lib)
