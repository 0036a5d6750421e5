# A sweep as the server holds it (server/sweep, label unit): request validation, scenes, job points.
if(TARGET jamflow_sweep)
  add_executable(sweep_test sweep_request_test.cpp job_points_test.cpp)
  target_link_libraries(sweep_test PRIVATE jamflow_sweep GTest::gtest_main)
  gtest_discover_tests(sweep_test TEST_PREFIX "Sweep." PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
