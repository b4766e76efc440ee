find_package(benchmark REQUIRED)
add_executable(fibreflow_bench bench_engine.cpp bench_slot.cpp)
target_link_libraries(fibreflow_bench PRIVATE fibreflow::core benchmark::benchmark fibreflow_warnings
                      fibreflow_sanitizers)
target_compile_definitions(fibreflow_bench PRIVATE FIBREFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(stiff_comparison stiff_comparison.cpp)
target_link_libraries(stiff_comparison PRIVATE fibreflow::core fmt::fmt fibreflow_warnings
                      fibreflow_sanitizers)
