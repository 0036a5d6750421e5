# Job store tests: real SQLite files in temporary folders, real jamflow-worker processes where a
# store is shared with one (label integration). The worker's own tests are in tests/worker.
if(NOT TARGET jamflow_store)  # kernel-only builds (JAMFLOW_KERNEL_ONLY) have no store
  return()
endif()
find_package(SQLite3 REQUIRED)
function(jamflow_store_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE jamflow_store jamflow_kernel SQLite::SQLite3 GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE JAMFLOW_WORKER_BINARY="$<TARGET_FILE:jamflow-worker>")
  add_dependencies(${name} jamflow-worker)
  gtest_discover_tests(${name} PROPERTIES LABELS integration TIMEOUT 150 DISCOVERY_TIMEOUT 60)
endfunction()

jamflow_store_test(job_store_test)
jamflow_store_test(identity_test)
target_compile_definitions(identity_test PRIVATE JAMFLOW_STORE_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")
