# The worker (worker/): its command line on real jamflow-worker processes, the work loop on a real
# store with kill -9 and checkpoints (label integration), and the table of lent cores (unit).
if(NOT TARGET jamflow-worker)
  return()
endif()

add_executable(worker_cli_test worker_cli_test.cpp)
target_link_libraries(worker_cli_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(worker_cli_test PRIVATE JAMFLOW_WORKER="$<TARGET_FILE:jamflow-worker>")
add_dependencies(worker_cli_test jamflow-worker)
gtest_discover_tests(worker_cli_test PROPERTIES LABELS integration DISCOVERY_TIMEOUT 60)

add_executable(openmp_wait_test openmp_wait_test.cpp)
target_link_libraries(openmp_wait_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(openmp_wait_test PRIVATE JAMFLOW_WORKER="$<TARGET_FILE:jamflow-worker>")
add_dependencies(openmp_wait_test jamflow-worker)
gtest_discover_tests(openmp_wait_test PROPERTIES LABELS integration DISCOVERY_TIMEOUT 60)

# The work loop shares a store with the test: the store's test support (tests/store) is its fixture.
if(TARGET jamflow_store)
  find_package(SQLite3 REQUIRED)
  add_executable(worker_test worker_test.cpp)
  target_include_directories(worker_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/store)
  target_link_libraries(worker_test PRIVATE jamflow_store jamflow_kernel SQLite::SQLite3 GTest::gtest_main)
  target_compile_definitions(worker_test PRIVATE JAMFLOW_WORKER_BINARY="$<TARGET_FILE:jamflow-worker>")
  add_dependencies(worker_test jamflow-worker)
  gtest_discover_tests(worker_test PROPERTIES LABELS integration TIMEOUT 150 DISCOVERY_TIMEOUT 60)
endif()

if(TARGET jamflow_worker_lib)
  add_executable(core_share_test core_share_test.cpp)
  target_link_libraries(core_share_test PRIVATE jamflow_worker_lib GTest::gtest_main)
  gtest_discover_tests(core_share_test PROPERTIES LABELS unit TIMEOUT 60 DISCOVERY_TIMEOUT 60)
endif()
