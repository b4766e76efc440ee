add_executable(fibreflow fibreflow/main.cpp)
target_link_libraries(fibreflow PRIVATE fibreflow::core CLI11::CLI11 fibreflow_warnings
                      fibreflow_sanitizers)
