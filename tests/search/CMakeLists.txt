# The f_c search (server/search, label unit), no HTTP: the design's rounds, seeds and stop rules
# (f50_design_test), and the evaluation of a series' jobs from memory (f50_search_test).
if(TARGET jamflow_search_design)
  add_executable(f50_design_test f50_design_test.cpp)
  target_link_libraries(f50_design_test PRIVATE jamflow_search_design GTest::gtest_main)
  gtest_discover_tests(f50_design_test TEST_PREFIX "Search." PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
if(TARGET jamflow_search)
  add_executable(f50_search_test f50_search_test.cpp)
  target_link_libraries(f50_search_test PRIVATE jamflow_search GTest::gtest_main)
  gtest_discover_tests(f50_search_test TEST_PREFIX "Search." PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
