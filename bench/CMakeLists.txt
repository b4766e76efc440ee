find_package(benchmark REQUIRED)
add_executable(fibreflow_bench bench_engine.cpp)
target_link_libraries(fibreflow_bench PRIVATE fibreflow::core benchmark::benchmark fibreflow_warnings)
