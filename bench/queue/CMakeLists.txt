# queue_overhead: what the job queue costs per job (claim, heartbeats, completion) next to the
# job's run time, and the particle-steps shared preparation saves on a 10-force sweep.
if(NOT TARGET jamflow_store)  # kernel-only builds (JAMFLOW_KERNEL_ONLY) have no store
  return()
endif()
find_package(CLI11 REQUIRED)
add_executable(queue_overhead queue_overhead.cpp)
target_link_libraries(queue_overhead PRIVATE jamflow_store jamflow_kernel CLI11::CLI11)
