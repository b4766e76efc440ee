find_package(GTest REQUIRED)
include(GoogleTest)

add_executable(fibreflow_unit_tests
  test_static_deflection.cpp
  test_physics.cpp
  test_flows.cpp
  test_numerics.cpp
  test_case_file.cpp
)
target_link_libraries(fibreflow_unit_tests PRIVATE fibreflow::core GTest::gtest_main
                      fibreflow_warnings fibreflow_sanitizers)
gtest_discover_tests(fibreflow_unit_tests DISCOVERY_TIMEOUT 60)
