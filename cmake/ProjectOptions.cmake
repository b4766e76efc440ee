# Compiler warnings and sanitizers live on interface targets that the
# project's own targets link, never in global flags.
add_library(fibreflow_warnings INTERFACE)
target_compile_options(fibreflow_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
  -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual
  $<$<BOOL:${FIBREFLOW_WARNINGS_AS_ERRORS}>:-Werror>)

add_library(fibreflow_sanitizers INTERFACE)
if(FIBREFLOW_FUZZ)
  # libFuzzer build (fuzz/README.md): everything that links fibreflow_sanitizers
  # gets coverage instrumentation plus ASan/UBSan; the fuzz targets add
  # -fsanitize=fuzzer themselves. -UNDEBUG keeps assert()/eigen_assert live
  # in the optimised build so that broken internal contracts are findings.
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FIBREFLOW_FUZZ needs clang (use the 'fuzz' preset)")
  endif()
  set(FIBREFLOW_SANITIZERS "fuzzer-no-link,address,undefined")
  # Coverage feedback only from the input readers' own code
  # (fuzz/coverage_allowlist.txt, less the inlined library code in
  # fuzz/coverage_ignorelist.txt).
  target_compile_options(fibreflow_sanitizers INTERFACE -UNDEBUG
    "-fsanitize-coverage-allowlist=${PROJECT_SOURCE_DIR}/fuzz/coverage_allowlist.txt"
    "-fsanitize-coverage-ignorelist=${PROJECT_SOURCE_DIR}/fuzz/coverage_ignorelist.txt")
endif()
if(FIBREFLOW_SANITIZERS)
  target_compile_options(fibreflow_sanitizers INTERFACE
    -fsanitize=${FIBREFLOW_SANITIZERS} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(fibreflow_sanitizers INTERFACE -fsanitize=${FIBREFLOW_SANITIZERS})
endif()

# Interface preconditions (include/fibreflow/base/contracts.hpp): checked
# in the ci, asan and dev presets, compiled out elsewhere.
if(FIBREFLOW_CONTRACTS)
  target_compile_definitions(fibreflow_sanitizers INTERFACE FIBREFLOW_CHECK_CONTRACTS)
endif()
