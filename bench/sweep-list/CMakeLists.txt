# sweep_list: GET /v1/sweeps and an idle fc_search pass against the store's size (100 to 10,000
# searches of 10 series, no worker), on a real ApiServer in the bench's process.
if(NOT TARGET jamflow_server_lib)
  return()
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(SWEEP_LIST_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_executable(sweep_list sweep_list.cpp)
target_link_libraries(sweep_list PRIVATE jamflow_server_lib jamflow_store PkgConfig::SWEEP_LIST_HTTPLIB
  Threads::Threads)
