# Cluster tests: the lease API and jamflow-worker over HTTP against a real jamflow-server and a
# real SQLite file (label integration).
if(NOT TARGET jamflow-server OR NOT TARGET jamflow-worker)
  return()
endif()
find_package(PkgConfig REQUIRED)
pkg_check_modules(CLUSTER_TEST_HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
add_executable(lease_test lease_test.cpp)
target_link_libraries(lease_test PRIVATE jamflow_store jamflow_kernel PkgConfig::CLUSTER_TEST_HTTPLIB
  nlohmann_json::nlohmann_json GTest::gtest_main Threads::Threads)
target_compile_definitions(lease_test PRIVATE JAMFLOW_SERVER_BIN="$<TARGET_FILE:jamflow-server>"
  JAMFLOW_WORKER_BIN="$<TARGET_FILE:jamflow-worker>" JAMFLOW_WORKER_BINARY="$<TARGET_FILE:jamflow-worker>")
add_dependencies(lease_test jamflow-server jamflow-worker)
gtest_discover_tests(lease_test PROPERTIES LABELS integration TIMEOUT 120 DISCOVERY_TIMEOUT 60)


# Against a real one-node SLURM (scripts/slurm-local); needs root and slurmctld, slurmd,
# slurm-client and munge (scripts/install-deps). Skips (ctest: "Skipped") where SLURM cannot run
# at all (not root, a package missing); fails when it should start and does not. About 2 minutes
# (one case holds the server down for the issue's 30 s): label slow, so the sanitizer pass skips it.
if(TARGET jamflow)
  add_executable(slurm_test slurm_test.cpp)
  target_link_libraries(slurm_test PRIVATE jamflow_store jamflow_kernel nlohmann_json::nlohmann_json GTest::gtest
    Threads::Threads)
  target_compile_definitions(slurm_test PRIVATE JAMFLOW_SERVER_BIN="$<TARGET_FILE:jamflow-server>"
    JAMFLOW_WORKER_BIN="$<TARGET_FILE:jamflow-worker>" JAMFLOW_WORKER_BINARY="$<TARGET_FILE:jamflow-worker>"
    JAMFLOW_CLI_BIN="$<TARGET_FILE:jamflow>" JAMFLOW_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(slurm_test jamflow-server jamflow-worker jamflow)
  # One suite: the SLURM daemons are started once for all its cases (RUN_SERIAL: they own the node).
  add_test(NAME slurm_test COMMAND slurm_test)
  set_tests_properties(slurm_test PROPERTIES LABELS "integration;slow;cluster" TIMEOUT 400 RUN_SERIAL TRUE
    SKIP_REGULAR_EXPRESSION "\\[  SKIPPED \\]")
endif()
