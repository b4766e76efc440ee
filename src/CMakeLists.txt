# One folder per layer, each using only the layers before it in this list
# (docs/architecture.md). The build enforces it: each layer is an object
# library that sees, through a generated include root, only its own headers
# and those of the layers below it (symbolic links under
# <build>/layers/<layer>/fibreflow/), and only its own private headers in
# src/<layer>/; an include of a higher layer's header does not compile.
# fibreflow_core (fibreflow::fibreflow when installed) is all of them in
# one static library with the whole include/ tree on its interface.
set(FIBREFLOW_LAYERS base geometry flow fibre integrate dynamics contact io screen driver)
set(FIBREFLOW_LAYER_SOURCES_base
    base/errors.cpp base/interrupt.cpp base/random.cpp base/parallel.cpp base/quadrature.cpp
    base/files.cpp)
set(FIBREFLOW_LAYER_SOURCES_geometry geometry/rest_shape.cpp geometry/walls.cpp)
set(FIBREFLOW_LAYER_SOURCES_flow
    flow/analytic_flows.cpp flow/stokes_ns_solver.cpp flow/gridded_flow.cpp flow/slot_flow.cpp
    flow/slot_pulse.cpp
    flow/periodic_flow.cpp)
set(FIBREFLOW_LAYER_SOURCES_fibre
    fibre/fibre_model.cpp fibre/modal_arc_model.cpp fibre/rod_model.cpp)
set(FIBREFLOW_LAYER_SOURCES_integrate
    integrate/integrator.cpp integrate/driver_common.cpp integrate/odeint_driver.cpp
    integrate/rosenbrock_driver.cpp integrate/cvode_driver.cpp)
set(FIBREFLOW_LAYER_SOURCES_dynamics dynamics/fibre_dynamics.cpp)
set(FIBREFLOW_LAYER_SOURCES_contact contact/contact.cpp)
set(FIBREFLOW_LAYER_SOURCES_io io/case_file.cpp io/output.cpp io/probe.cpp)
set(FIBREFLOW_LAYER_SOURCES_screen
    screen/scenario.cpp screen/screening.cpp screen/hfcrit.cpp screen/population.cpp screen/population_run.cpp screen/table_run.cpp
    screen/sweep.cpp)
set(FIBREFLOW_LAYER_SOURCES_driver driver/simulation.cpp)

configure_file(${PROJECT_SOURCE_DIR}/include/fibreflow/version.hpp.in
               ${PROJECT_BINARY_DIR}/generated/fibreflow/version.hpp @ONLY)

# What every layer's code may use from outside the project.
add_library(fibreflow_layer_dependencies INTERFACE)
target_link_libraries(fibreflow_layer_dependencies INTERFACE
  Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json Boost::headers tomlplusplus::tomlplusplus
  SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
  SUNDIALS::sunlinsoldense_shared Threads::Threads fibreflow_warnings fibreflow_sanitizers)
target_include_directories(fibreflow_layer_dependencies SYSTEM INTERFACE ${RANDOM123_INCLUDE_DIR})
target_compile_features(fibreflow_layer_dependencies INTERFACE cxx_std_20)
if(MPI_CXX_FOUND)
  target_link_libraries(fibreflow_layer_dependencies INTERFACE MPI::MPI_CXX)
  target_compile_definitions(fibreflow_layer_dependencies INTERFACE FIBREFLOW_HAVE_MPI)
endif()

set(layers_root ${PROJECT_BINARY_DIR}/layers)
set(below "")
set(objects "")
foreach(layer IN LISTS FIBREFLOW_LAYERS)
  list(APPEND below ${layer})
  set(root ${layers_root}/${layer})
  file(REMOVE_RECURSE ${root})
  file(MAKE_DIRECTORY ${root}/public/fibreflow ${root}/private)
  foreach(visible IN LISTS below)
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/include/fibreflow/${visible}
         ${root}/public/fibreflow/${visible} SYMBOLIC)
  endforeach()
  file(CREATE_LINK ${PROJECT_BINARY_DIR}/generated/fibreflow/version.hpp
       ${root}/public/fibreflow/version.hpp SYMBOLIC)
  file(CREATE_LINK ${CMAKE_CURRENT_SOURCE_DIR}/${layer} ${root}/private/${layer} SYMBOLIC)
  add_library(fibreflow_${layer} OBJECT ${FIBREFLOW_LAYER_SOURCES_${layer}})
  target_include_directories(fibreflow_${layer} PRIVATE ${root}/public ${root}/private)
  target_link_libraries(fibreflow_${layer} PRIVATE fibreflow_layer_dependencies)
  list(APPEND objects $<TARGET_OBJECTS:fibreflow_${layer}>)
endforeach()

add_library(fibreflow_core STATIC ${objects})
add_library(fibreflow::core ALIAS fibreflow_core)
add_library(fibreflow::fibreflow ALIAS fibreflow_core)  # the installed package's name
set_target_properties(fibreflow_core PROPERTIES EXPORT_NAME fibreflow)
target_include_directories(fibreflow_core PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(fibreflow_core
  PUBLIC Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json Threads::Threads
  PRIVATE Boost::headers tomlplusplus::tomlplusplus
          $<BUILD_INTERFACE:fibreflow_warnings> $<BUILD_INTERFACE:fibreflow_sanitizers>
          SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
          SUNDIALS::sunlinsoldense_shared)
target_compile_features(fibreflow_core PUBLIC cxx_std_20)
if(MPI_CXX_FOUND)
  target_link_libraries(fibreflow_core PRIVATE MPI::MPI_CXX)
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
