# Kernel tests: physics (label physics) and unit checks (label unit).
function(jamflow_kernel_test name label)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE jamflow_kernel GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE JAMFLOW_REFERENCE_DIR="${JAMFLOW_REFERENCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

jamflow_kernel_test(scene_test unit)
