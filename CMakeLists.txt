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
option(FIBREFLOW_CONTRACTS "Check interface preconditions (FIBREFLOW_EXPECTS, contracts.hpp)" OFF)
option(FIBREFLOW_SLOW_CHECKS "Build tools/convergence_tables and register its test (tools/slow_checks.sh)" ON)
# Extra flags for the test suite's and the Python module's own translation
# units (the library keeps CMAKE_BUILD_TYPE's), e.g. "-O1" to compile them a
# third faster where their own code's speed does not matter.
set(FIBREFLOW_TEST_COMPILE_OPTIONS "" CACHE STRING "Extra compile options of the tests and bindings")
set(FIBREFLOW_SANITIZERS "" CACHE STRING "Comma-separated -fsanitize= list (e.g. address,undefined)")

# The Python module (python/): for Debian's interpreter, whose numpy,
# pandas and pytest the README's install command provides; ON when
# pybind11 and the interpreter's headers are there. It needs the library
# compiled position-independent.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 COMPONENTS Interpreter Development.Module QUIET)
if(Python_FOUND)
  find_package(pybind11 2.10 CONFIG QUIET)
endif()
if(pybind11_FOUND AND NOT FIBREFLOW_FUZZ)
  set(python_default ON)
else()
  set(python_default OFF)
endif()
option(FIBREFLOW_PYTHON "Build the Python module (python/, docs/python.md)" ${python_default})
if(FIBREFLOW_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(GNUInstallDirs)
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
include(Install)

if(FIBREFLOW_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FIBREFLOW_PYTHON)
  add_subdirectory(python)
endif()
if(FIBREFLOW_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(FIBREFLOW_SLOW_CHECKS)
  add_subdirectory(tools)
endif()
if(FIBREFLOW_FUZZ)
  add_subdirectory(fuzz)
endif()
