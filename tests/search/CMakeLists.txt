# The f_c search's design (server/search, label unit): rounds, seeds and stop rules, no HTTP.
if(TARGET jamflow_search_design)
  add_executable(f50_design_test f50_design_test.cpp)
  target_link_libraries(f50_design_test PRIVATE jamflow_search_design GTest::gtest_main)
  gtest_discover_tests(f50_design_test TEST_PREFIX "Search." PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
