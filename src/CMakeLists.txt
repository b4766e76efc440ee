# One folder per layer, each using only the layers above it in this list
# (docs/architecture.md).
add_library(fibreflow_core
  base/errors.cpp
  base/interrupt.cpp
  base/random.cpp
  base/parallel.cpp
  base/quadrature.cpp
  geometry/rest_shape.cpp
  geometry/walls.cpp
  flow/analytic_flows.cpp
  flow/stokes_ns_solver.cpp
  flow/gridded_flow.cpp
  fibre/fibre_model.cpp
  fibre/modal_arc_model.cpp
  fibre/rod_model.cpp
  dynamics/fibre_dynamics.cpp
  integrate/integrator.cpp
  integrate/driver_common.cpp
  integrate/odeint_driver.cpp
  integrate/rosenbrock_driver.cpp
  integrate/cvode_driver.cpp
  contact/contact.cpp
  screen/slot_flow.cpp
  screen/screening.cpp
  screen/population.cpp
  screen/population_run.cpp
  screen/table_run.cpp
  screen/sweep.cpp
  io/case_file.cpp
  io/output.cpp
  driver/simulation.cpp
)
add_library(fibreflow::core ALIAS fibreflow_core)
add_library(fibreflow::fibreflow ALIAS fibreflow_core)  # the installed package's name
set_target_properties(fibreflow_core PROPERTIES EXPORT_NAME fibreflow)
configure_file(${PROJECT_SOURCE_DIR}/include/fibreflow/version.hpp.in
               ${PROJECT_BINARY_DIR}/generated/fibreflow/version.hpp @ONLY)
target_include_directories(fibreflow_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(fibreflow_core
  PUBLIC Eigen3::Eigen fmt::fmt
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE Boost::headers tomlplusplus::tomlplusplus
          $<BUILD_INTERFACE:fibreflow_warnings> $<BUILD_INTERFACE:fibreflow_sanitizers>
          SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
          SUNDIALS::sunlinsoldense_shared)
target_compile_features(fibreflow_core PUBLIC cxx_std_20)
target_include_directories(fibreflow_core SYSTEM PRIVATE ${RANDOM123_INCLUDE_DIR})
target_include_directories(fibreflow_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})  # internal headers
target_link_libraries(fibreflow_core PUBLIC Threads::Threads)
if(MPI_CXX_FOUND)
  target_link_libraries(fibreflow_core PRIVATE MPI::MPI_CXX)
  target_compile_definitions(fibreflow_core PRIVATE FIBREFLOW_HAVE_MPI)
endif()

# The node loops of the assembly carry `#pragma omp simd` reductions:
# -fopenmp-simd lets GCC vectorise them (summing in vector lanes, the same
# order every run) without linking an OpenMP runtime.
set_source_files_properties(fibre/modal_arc_model.cpp PROPERTIES COMPILE_OPTIONS "-fopenmp-simd")

# Boost 1.74's uBLAS (used by Odeint's rosenbrock4) calls
# std::allocator::construct, which C++20 removed. The Odeint driver's
# translation unit is therefore compiled as C++17; the headers it includes
# (integrator.hpp, driver_common.hpp) are C++17-clean and no C++20 type
# crosses that boundary.
set_source_files_properties(integrate/odeint_driver.cpp PROPERTIES COMPILE_OPTIONS "-std=c++17")
