# Analysis tests (label unit), one file per module: synthetic data with known phi_c, B, f_c and
# collapse (paper_model.hpp is the model they draw it from).
if(TARGET jamflow_analysis)
  foreach(name threshold_test pressure_fit_test collapse_test)
    add_executable(${name} ${name}.cpp)
    target_link_libraries(${name} PRIVATE jamflow_analysis GTest::gtest_main)
    gtest_discover_tests(${name} TEST_PREFIX "Analysis." PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
  endforeach()
  add_executable(continuum_model_test continuum_model_test.cpp)
  target_link_libraries(continuum_model_test PRIVATE jamflow_analysis GTest::gtest_main)
  gtest_discover_tests(continuum_model_test TEST_PREFIX "Analysis." PROPERTIES LABELS "unit;physics" DISCOVERY_TIMEOUT 60)
  add_executable(continuum_fit_test continuum_fit_test.cpp)
  target_link_libraries(continuum_fit_test PRIVATE jamflow_analysis GTest::gtest_main)
  gtest_discover_tests(continuum_fit_test TEST_PREFIX "Analysis." PROPERTIES LABELS unit DISCOVERY_TIMEOUT 60)
endif()
if(TARGET jamflow_analysis)
  add_executable(f50_estimate_test f50_estimate_test.cpp)
  target_link_libraries(f50_estimate_test PRIVATE jamflow_analysis GTest::gtest_main)
  gtest_discover_tests(f50_estimate_test TEST_PREFIX "Analysis." PROPERTIES LABELS "unit;physics" DISCOVERY_TIMEOUT 60)
endif()
# The reproduction page's own analyses (scripts/reproduction: the slope of Pi at phi_c, the slip).
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME Analysis.ReproductionScripts
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/reproduction_scripts_test.py
                   ${PROJECT_SOURCE_DIR}/scripts/reproduction)
  set_tests_properties(Analysis.ReproductionScripts PROPERTIES LABELS "unit;physics")
endif()
# The quick reproduction end to end: scripts/reproduce --quick in a fresh store in this build
# folder, real server and workers (about 1-2 minutes on 2 cores; label slow).
if(Python3_Interpreter_FOUND AND TARGET jamflow-server)
  add_test(NAME Analysis.ReproduceQuick
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/reproduce_quick_test.py ${PROJECT_SOURCE_DIR}
                   ${CMAKE_BINARY_DIR})
  set_tests_properties(Analysis.ReproduceQuick PROPERTIES LABELS slow TIMEOUT 1800 RUN_SERIAL TRUE)
endif()
