# Server tests (label integration): an in-process jamflow-server on an ephemeral port, with
# synthetic results written through the store's worker API instead of running the kernel.
if(TARGET jamflow_server_lib)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
  add_executable(server_test sweeps_api_test.cpp analysis_api_test.cpp fc_search_api_test.cpp)
  target_link_libraries(server_test PRIVATE jamflow_server_lib jamflow_kernel PkgConfig::HTTPLIB GTest::gtest_main)
  target_compile_definitions(server_test PRIVATE JAMFLOW_SERVER_EXE="$<TARGET_FILE:jamflow-server>"
                             JAMFLOW_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(server_test jamflow-server)
  gtest_discover_tests(server_test TEST_PREFIX "Server." PROPERTIES LABELS integration TIMEOUT 60
                       DISCOVERY_TIMEOUT 60)
  add_executable(continuum_api_test continuum_api_test.cpp)
  target_link_libraries(continuum_api_test PRIVATE jamflow_server_lib PkgConfig::HTTPLIB GTest::gtest_main)
  target_compile_definitions(continuum_api_test PRIVATE JAMFLOW_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(continuum_api_test TEST_PREFIX "Server." PROPERTIES LABELS integration TIMEOUT 120
                       DISCOVERY_TIMEOUT 60)
endif()
# Security and availability (docs/security.md): the real jamflow-server binary on loopback.
if(TARGET jamflow-server)
  add_executable(security_test security_test.cpp)
  target_link_libraries(security_test PRIVATE jamflow_kernel nlohmann_json::nlohmann_json GTest::gtest_main
                        Threads::Threads)
  target_compile_definitions(security_test PRIVATE JAMFLOW_SERVER_EXE="$<TARGET_FILE:jamflow-server>")
  add_dependencies(security_test jamflow-server)
  gtest_discover_tests(security_test TEST_PREFIX "Server." PROPERTIES LABELS integration TIMEOUT 60
                       DISCOVERY_TIMEOUT 60)
endif()

# The dashboard routes (tests/server/dashboard_test.cpp), with or without the embedded files.
if(TARGET jamflow_server_lib)
  add_executable(dashboard_test dashboard_test.cpp)
  target_include_directories(dashboard_test PRIVATE ${PROJECT_SOURCE_DIR}/server/http/src)
  target_link_libraries(dashboard_test PRIVATE jamflow_server_lib PkgConfig::HTTPLIB GTest::gtest_main)
  gtest_discover_tests(dashboard_test TEST_PREFIX "Server." PROPERTIES LABELS integration TIMEOUT 60
                       DISCOVERY_TIMEOUT 60)
endif()
