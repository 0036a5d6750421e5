# lease_load: many simulated workers (threads, no simulation) leasing tiny jobs from a real
# jamflow-server over loopback HTTP, beside readers polling the sweep: claims per second,
# latency quantiles, exactly-once check; --ab compares shared and own read connections.
if(NOT TARGET jamflow_server_lib OR NOT TARGET jamflow_job_queue)
  return()
endif()
find_package(CLI11 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LEASE_LOAD_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_executable(lease_load lease_load.cpp)
target_link_libraries(lease_load PRIVATE jamflow_server_lib jamflow_job_queue jamflow_store CLI11::CLI11
  PkgConfig::LEASE_LOAD_HTTPLIB Threads::Threads)
