# One folder of tests per component; each owns its CMakeLists.txt.
set(JAMFLOW_REFERENCE_DIR "${CMAKE_SOURCE_DIR}/../shared/reference" CACHE PATH
    "Folder holding lammps-forces-50x50.dump (the LAMMPS reference forces)")
# Test code that drives processes, HTTP and JSON is compiled without optimisation: its run time
# is that of the optimised binaries it drives, while at -O3 its compile time was most of CI's
# build (server_test.cpp: 51 s of CPU at -O3, 23 s at -O0 on a Skylake-SP at 2.0 GHz). Kernel
# and stress tests keep the build type's level: their own loops (brute-force references) work.
set(_jamflow_unoptimised_test_dirs analysis client cluster dashboard search server store sweep worker)
file(GLOB _jamflow_test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _jamflow_test_dirs)
foreach(dir ${_jamflow_test_dirs})
  get_filename_component(_name ${dir} NAME)
  # The stress tests use only the kernel and the worker's run verb is built too, so they and the
  # worker's command-line tests are built in a kernel-only build too.
  if(JAMFLOW_KERNEL_ONLY AND NOT _name STREQUAL "kernel" AND NOT _name STREQUAL "stress" AND NOT _name STREQUAL "worker")
    continue()
  endif()
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
    if(_name IN_LIST _jamflow_unoptimised_test_dirs)
      get_property(_targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
      foreach(_target ${_targets})
        get_target_property(_type ${_target} TYPE)
        if(_type STREQUAL "EXECUTABLE")
          target_compile_options(${_target} PRIVATE -O0)  # after the build type's -O: the last -O wins
        endif()
      endforeach()
    endif()
  endif()
endforeach()
