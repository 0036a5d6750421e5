# The analysis of the paper as pure functions (no I/O, no store); Eigen for least squares.
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(jamflow_analysis STATIC
  src/threshold.cpp
  src/student_t.cpp
  src/pressure_fit.cpp
  src/collapse.cpp
  src/f50_estimate.cpp
  src/continuum_model.cpp
  src/continuum_fit.cpp
)
target_include_directories(jamflow_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(jamflow_analysis PUBLIC Eigen3::Eigen)
