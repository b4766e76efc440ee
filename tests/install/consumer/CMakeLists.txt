# A project that uses an installed fibreflow (tests/install/consumer.sh):
# find_package, link fibreflow::fibreflow, run a case from code.
cmake_minimum_required(VERSION 3.25)
project(fibreflow_consumer LANGUAGES CXX)
find_package(fibreflow 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE fibreflow::fibreflow)
