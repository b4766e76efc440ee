add_executable(convergence_tables convergence_tables.cpp)
target_link_libraries(convergence_tables PRIVATE fibreflow::core fibreflow_warnings
                      fibreflow_sanitizers)
