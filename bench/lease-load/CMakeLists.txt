# lease_load: many simulated workers (threads, no simulation) leasing tiny jobs from a real
# jamflow-server over loopback HTTP: claims per second, latency quantiles, exactly-once check.
if(NOT TARGET jamflow_server_lib OR NOT TARGET jamflow_job_queue)
  return()
endif()
find_package(CLI11 REQUIRED)
add_executable(lease_load lease_load.cpp)
target_link_libraries(lease_load PRIVATE jamflow_server_lib jamflow_job_queue jamflow_store CLI11::CLI11
  Threads::Threads)
