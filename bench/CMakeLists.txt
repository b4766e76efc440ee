find_package(benchmark REQUIRED)
add_executable(fibreflow_bench bench_engine.cpp bench_slot.cpp)
target_link_libraries(fibreflow_bench PRIVATE fibreflow::core benchmark::benchmark fibreflow_warnings)
target_compile_definitions(fibreflow_bench PRIVATE FIBREFLOW_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
