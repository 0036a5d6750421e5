# jamflow: dense granular flow between rough plates near jamming, as a service.
cmake_minimum_required(VERSION 3.22)
project(jamflow VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Off by default: the binary runs on any x86-64 and picks its step kernels' path at run time
# (kernel/src/kernel_path.cpp). On, everything is compiled for the build machine's CPU only.
option(JAMFLOW_NATIVE "Compile for the build machine's CPU (-march=native)" OFF)
option(JAMFLOW_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(JAMFLOW_BUILD_TESTS "Build the GoogleTest suite" ON)
option(JAMFLOW_BUILD_BENCH "Build the benchmarks" ON)
option(JAMFLOW_KERNEL_ONLY "Build only the kernel, the worker's run verb and the kernel tests" OFF)

add_compile_options(-Wall -Wextra -Wpedantic)
# sqrt without errno lets the compiler vectorise the pair loop.
add_compile_options(-fno-math-errno)
if(JAMFLOW_NATIVE AND NOT JAMFLOW_SANITIZE)
  add_compile_options(-march=native)
endif()
if(JAMFLOW_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenMP REQUIRED)
find_package(Threads REQUIRED)

# Provenance recorded in every result: version, compiler and flags (here), the git commit and
# dirty flag (taken at every build: kernel/CMakeLists.txt, cmake/git_provenance.cmake).
string(TOUPPER "${CMAKE_BUILD_TYPE}" _jamflow_bt)
set(JAMFLOW_COMPILER_FLAGS "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_jamflow_bt}}")
get_directory_property(_jamflow_opts COMPILE_OPTIONS)
string(JOIN " " _jamflow_opts_str ${_jamflow_opts})
set(JAMFLOW_COMPILER_FLAGS "${JAMFLOW_COMPILER_FLAGS} ${_jamflow_opts_str}")

if(JAMFLOW_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# Each component owns its CMakeLists.txt; see ARCHITECTURE.md for the allowed arrows.
add_subdirectory(common)
add_subdirectory(kernel)
foreach(component server client)
  if(NOT JAMFLOW_KERNEL_ONLY AND EXISTS ${CMAKE_SOURCE_DIR}/${component}/CMakeLists.txt)
    add_subdirectory(${component})
  endif()
endforeach()
if(EXISTS ${CMAKE_SOURCE_DIR}/worker/CMakeLists.txt)
  add_subdirectory(worker)
endif()
if(JAMFLOW_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(JAMFLOW_BUILD_BENCH AND NOT JAMFLOW_KERNEL_ONLY AND EXISTS ${CMAKE_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
