# libFuzzer targets (fuzz/README.md). Configured only with -DFIBREFLOW_FUZZ=ON,
# normally through the "fuzz" preset; cmake/ProjectOptions.cmake then builds
# fibreflow_core with -fsanitize=fuzzer-no-link,address,undefined and these
# targets add -fsanitize=fuzzer (libFuzzer's main) on top.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "fuzz/: libFuzzer targets need clang (cmake --preset fuzz)")
endif()
if(FIBREFLOW_BUILD_TESTS OR FIBREFLOW_BUILD_BENCHMARKS)
  message(WARNING "fuzz build with tests/benchmarks ON: they are instrumented too (slow); "
                  "the 'fuzz' preset turns them off")
endif()

add_library(fibreflow_fuzz_flags INTERFACE)
target_compile_options(fibreflow_fuzz_flags INTERFACE
  -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer -UNDEBUG
  "-fsanitize-coverage-ignorelist=${PROJECT_SOURCE_DIR}/fuzz/coverage_ignorelist.txt")
target_link_options(fibreflow_fuzz_flags INTERFACE -fsanitize=fuzzer,address,undefined)

foreach(name IN ITEMS fuzz_case_file fuzz_flow_import fuzz_class_table fuzz_rest_shape)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE fibreflow::core fibreflow_warnings fibreflow_fuzz_flags)
endforeach()
