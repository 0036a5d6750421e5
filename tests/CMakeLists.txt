# One folder of tests per component; each owns its CMakeLists.txt.
set(JAMFLOW_REFERENCE_DIR "${CMAKE_SOURCE_DIR}/../shared/reference" CACHE PATH
    "Folder holding lammps-forces-50x50.dump (the LAMMPS reference forces)")
file(GLOB _jamflow_test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
list(SORT _jamflow_test_dirs)
foreach(dir ${_jamflow_test_dirs})
  get_filename_component(_name ${dir} NAME)
  # The stress tests use only the kernel, so they are built in a kernel-only build too.
  if(JAMFLOW_KERNEL_ONLY AND NOT _name STREQUAL "kernel" AND NOT _name STREQUAL "stress")
    continue()
  endif()
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
