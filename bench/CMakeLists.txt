# Benchmarks: executables and scripts that print figures (never tests). Subfolders that have
# a CMakeLists.txt (e.g. bench/queue) add their own targets.
file(GLOB _jamflow_bench_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _jamflow_bench_dirs)
foreach(dir ${_jamflow_bench_dirs})
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The kernel on a LAMMPS data file, driven by bench/vs-lammps.
add_executable(kernel_driver kernel_driver.cpp)
target_link_libraries(kernel_driver PRIVATE jamflow_kernel)

# Google Benchmark cases for the hot parts of the kernel.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(bench_kernel kernel/bench_kernel.cpp)
  target_link_libraries(bench_kernel PRIVATE jamflow_kernel benchmark::benchmark)
endif()

# One core's measured limits (triad bandwidth, FMA and sqrt/division throughput), for the
# physical-limit estimate of bench/vs-lammps.
add_executable(machine_limits machine_limits.cpp)
target_link_libraries(machine_limits PRIVATE jamflow_kernel)

# The f_c search's interval coverage on synthetic sides (docs/analysis.md, "f_c as a measurement").
add_executable(f50_coverage f50_coverage.cpp)
target_link_libraries(f50_coverage PRIVATE jamflow_search_design)
add_executable(f50_estimate f50_estimate.cpp)
target_link_libraries(f50_estimate PRIVATE jamflow_analysis)
