# Tests of common/ (label unit): real files, real pipes and real forked processes, no server.
add_executable(log_test log_test.cpp)
target_link_libraries(log_test PRIVATE jamflow_common GTest::gtest_main Threads::Threads)
gtest_discover_tests(log_test PROPERTIES LABELS unit TIMEOUT 120 DISCOVERY_TIMEOUT 60)
add_executable(file_io_test file_io_test.cpp)
target_link_libraries(file_io_test PRIVATE jamflow_common GTest::gtest_main Threads::Threads)
gtest_discover_tests(file_io_test PROPERTIES LABELS unit TIMEOUT 120 DISCOVERY_TIMEOUT 60)
