# Client tests: table, CSV, SVG and error paths (label unit), and the CLI end to end against a
# real jamflow-server and real workers (label integration).
find_package(Python3 COMPONENTS Interpreter)

add_executable(client_table_test table_test.cpp)
target_link_libraries(client_table_test PRIVATE jamflow_client_lib GTest::gtest_main)
gtest_discover_tests(client_table_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

add_executable(client_errors_test cli_errors_test.cpp)
target_link_libraries(client_errors_test PRIVATE jamflow_client_lib GTest::gtest_main)
gtest_discover_tests(client_errors_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)

if(Python3_Interpreter_FOUND)
  add_executable(client_svg_test svg_test.cpp)
  target_link_libraries(client_svg_test PRIVATE jamflow_client_lib GTest::gtest_main)
  target_compile_definitions(client_svg_test PRIVATE JAMFLOW_PYTHON3="${Python3_EXECUTABLE}"
                             JAMFLOW_CHECK_SVG="${CMAKE_CURRENT_SOURCE_DIR}/check_svg.py")
  gtest_discover_tests(client_svg_test PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()

# End to end against the real server and workers; skipped (GTEST_SKIP) when they are not built.
if(Python3_Interpreter_FOUND)
  add_executable(client_end_to_end_test end_to_end_test.cpp)
  target_link_libraries(client_end_to_end_test PRIVATE jamflow_client_lib GTest::gtest_main)
  set(_jamflow_server_bin "")
  set(_jamflow_worker_bin "")
  if(TARGET jamflow-server AND TARGET jamflow-worker)
    set(_jamflow_server_bin "$<TARGET_FILE:jamflow-server>")
    set(_jamflow_worker_bin "$<TARGET_FILE:jamflow-worker>")
    add_dependencies(client_end_to_end_test jamflow-server jamflow-worker)
  endif()
  target_compile_definitions(client_end_to_end_test PRIVATE
    JAMFLOW_SERVER_BIN="${_jamflow_server_bin}" JAMFLOW_WORKER_BIN="${_jamflow_worker_bin}"
    JAMFLOW_PYTHON3="${Python3_EXECUTABLE}" JAMFLOW_CHECK_SVG="${CMAKE_CURRENT_SOURCE_DIR}/check_svg.py")
  gtest_discover_tests(client_end_to_end_test PROPERTIES LABELS integration TIMEOUT 600 DISCOVERY_TIMEOUT 60)
endif()
