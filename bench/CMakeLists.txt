find_package(benchmark REQUIRED)
add_executable(fibreflow_bench bench_engine.cpp bench_slot.cpp bench_rod.cpp bench_inertia.cpp
               bench_attainable_v3.cpp)
# Only this translation unit is built for x86-64-v3; its benchmark checks
# the CPU before it runs anything.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set_source_files_properties(bench_attainable_v3.cpp PROPERTIES COMPILE_OPTIONS "-march=x86-64-v3")
endif()
target_link_libraries(fibreflow_bench PRIVATE fibreflow::core benchmark::benchmark fibreflow_warnings
                      fibreflow_sanitizers)
target_compile_definitions(fibreflow_bench PRIVATE FIBREFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(stiff_comparison stiff_comparison.cpp)
target_link_libraries(stiff_comparison PRIVATE fibreflow::core fmt::fmt fibreflow_warnings
                      fibreflow_sanitizers)

add_executable(screening_work_precision screening_work_precision.cpp)
target_link_libraries(screening_work_precision PRIVATE fibreflow::core fmt::fmt fibreflow_warnings
                      fibreflow_sanitizers)
