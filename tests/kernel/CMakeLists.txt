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
jamflow_kernel_test(rebuild_criterion_test physics)
jamflow_kernel_test(energy_test physics)
jamflow_kernel_test(simulation_test physics)
jamflow_kernel_test(stop_rules_test unit)
jamflow_kernel_test(checkpoint_test unit)
jamflow_kernel_test(schema_test unit)
target_compile_definitions(schema_test PRIVATE JAMFLOW_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# The step kernels' object files, one per instruction-set path, share no code with the program.
get_property(_jamflow_step_paths GLOBAL PROPERTY JAMFLOW_STEP_KERNEL_PATHS)
set(_jamflow_step_objects "")
foreach(path ${_jamflow_step_paths})
  list(APPEND _jamflow_step_objects $<TARGET_OBJECTS:jamflow_step_kernels_${path}>)
endforeach()
add_test(NAME KernelPath.StepKernelObjectsShareNoDefinitions
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/step_kernel_objects_check ${_jamflow_step_objects})
set_tests_properties(KernelPath.StepKernelObjectsShareNoDefinitions PROPERTIES LABELS unit)
jamflow_kernel_test(physics_guard_test physics)
