# Stress tests (label stress): dt ladder to 2.0, extreme scenes, fuzzed scene documents, a long
# run with a checkpoint in the middle. Scenes are tiny so the set also runs under ASan/UBSan.
function(jamflow_stress_test name)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE jamflow_kernel GTest::gtest_main)
  gtest_discover_tests(${name} PROPERTIES LABELS stress DISCOVERY_TIMEOUT 60)
endfunction()

jamflow_stress_test(dt_ladder_test)
jamflow_stress_test(extreme_scene_test)
jamflow_stress_test(scene_fuzz_test)
jamflow_stress_test(long_run_test)
