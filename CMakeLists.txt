cmake_minimum_required(VERSION 3.25)
project(fibreflow VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Curled flexible fibres in 2-D viscous flow")

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(FIBREFLOW_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(FIBREFLOW_BUILD_TESTS "Build the test suite" ON)
option(FIBREFLOW_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(FIBREFLOW_FUZZ "Build the libFuzzer targets in fuzz/ (clang only; see fuzz/README.md)" OFF)
set(FIBREFLOW_SANITIZERS "" CACHE STRING "Comma-separated -fsanitize= list (e.g. address,undefined)")

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(ProjectOptions)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(fmt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(SUNDIALS 6 REQUIRED)
find_package(Threads REQUIRED)
# Random123 is header-only (Debian librandom123-dev).
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
# MPI is optional: without it, populations run on the threads of one process.
option(FIBREFLOW_MPI "Build with MPI (populations over many machines)" ON)
if(FIBREFLOW_MPI)
  find_package(MPI COMPONENTS CXX)
endif()

add_subdirectory(src)
add_subdirectory(apps)

if(FIBREFLOW_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FIBREFLOW_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
add_subdirectory(tools)
if(FIBREFLOW_FUZZ)
  add_subdirectory(fuzz)
endif()
