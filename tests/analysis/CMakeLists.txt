# Analysis tests (label unit): synthetic data with known phi_c, B, f_c and collapse.
if(TARGET jamflow_analysis)
  add_executable(analysis_test analysis_test.cpp)
  target_link_libraries(analysis_test PRIVATE jamflow_analysis GTest::gtest_main)
  gtest_discover_tests(analysis_test TEST_PREFIX "Analysis." PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
