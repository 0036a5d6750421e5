# Kernel tests: physics (label physics) and unit checks (label unit).
function(jamflow_kernel_test name label)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE jamflow_kernel GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE JAMFLOW_REFERENCE_DIR="${JAMFLOW_REFERENCE_DIR}")
  gtest_discover_tests(${name} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

jamflow_kernel_test(scene_test unit)
jamflow_kernel_test(contact_test physics)
jamflow_kernel_test(forces_test unit)
jamflow_kernel_test(energy_test physics)
jamflow_kernel_test(simulation_test physics)
jamflow_kernel_test(checkpoint_test unit)
