# Job store and worker tests: real SQLite files in temporary folders, real jamflow-worker
# processes (label integration).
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
jamflow_store_test(worker_test)
jamflow_store_test(identity_test)
target_compile_definitions(identity_test PRIVATE JAMFLOW_STORE_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")

# The worker's table of lent cores: a unit test of worker/core_share.cpp (one fork, no store).
add_executable(core_share_test core_share_test.cpp)
target_link_libraries(core_share_test PRIVATE jamflow_worker_lib GTest::gtest_main)
gtest_discover_tests(core_share_test PROPERTIES LABELS unit TIMEOUT 60 DISCOVERY_TIMEOUT 60)
