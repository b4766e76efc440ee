# The Python module (docs/python.md): _fibreflow (pybind11) beside the
# package's __init__.py in <build>/python/fibreflow, so that
# PYTHONPATH=<build>/python imports the build; cmake --install puts both in
# FIBREFLOW_PYTHON_INSTALL_DIR under the prefix.
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(package_dir "${CMAKE_CURRENT_BINARY_DIR}/fibreflow")
pybind11_add_module(fibreflow_python MODULE NO_EXTRAS module.cpp)
set_target_properties(fibreflow_python PROPERTIES
  OUTPUT_NAME _fibreflow
  LIBRARY_OUTPUT_DIRECTORY "${package_dir}")
target_link_libraries(fibreflow_python PRIVATE fibreflow::core fibreflow_warnings
                      fibreflow_sanitizers)
separate_arguments(fibreflow_binding_options UNIX_COMMAND "${FIBREFLOW_TEST_COMPILE_OPTIONS}")
target_compile_options(fibreflow_python PRIVATE ${fibreflow_binding_options})
add_custom_command(TARGET fibreflow_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different
          "${CMAKE_CURRENT_SOURCE_DIR}/fibreflow/__init__.py" "${package_dir}/__init__.py"
  COMMENT "python/fibreflow/__init__.py into the build's package")

set(FIBREFLOW_PYTHON_INSTALL_DIR
    "${CMAKE_INSTALL_LIBDIR}/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where cmake --install puts the fibreflow Python package (under the prefix)")
install(TARGETS fibreflow_python LIBRARY DESTINATION "${FIBREFLOW_PYTHON_INSTALL_DIR}/fibreflow")
install(FILES fibreflow/__init__.py DESTINATION "${FIBREFLOW_PYTHON_INSTALL_DIR}/fibreflow")

if(FIBREFLOW_BUILD_TESTS)
  # The pytest suite (python/tests). Under the sanitizer build the module
  # needs the sanitizer runtimes preloaded into the uninstrumented python3.
  set(python_test_environment
      "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR}"
      "FIBREFLOW_COMMAND=$<TARGET_FILE:fibreflow>"
      "FIBREFLOW_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
      "PYTHONDONTWRITEBYTECODE=1")
  if(FIBREFLOW_SANITIZERS)
    set(preload "")
    foreach(runtime IN ITEMS libasan.so libubsan.so)
      execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=${runtime}
                      OUTPUT_VARIABLE path OUTPUT_STRIP_TRAILING_WHITESPACE)
      if(EXISTS "${path}")
        list(APPEND preload "${path}")
      endif()
    endforeach()
    list(JOIN preload ":" preload)
    list(APPEND python_test_environment "LD_PRELOAD=${preload}"
         "ASAN_OPTIONS=detect_leaks=0:detect_stack_use_after_return=0")
  endif()
  add_test(NAME python.pytest
           COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python.pytest PROPERTIES
    ENVIRONMENT "${python_test_environment}" LABELS python TIMEOUT 900)
  # The package as cmake --install puts it, imported from the prefix alone.
  add_test(NAME python.installed
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/installed.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/work/python.installed
                   ${FIBREFLOW_PYTHON_INSTALL_DIR} ${Python_EXECUTABLE})
  list(FILTER python_test_environment EXCLUDE REGEX "^PYTHONPATH=")
  set_tests_properties(python.installed PROPERTIES
    ENVIRONMENT "${python_test_environment}"
    LABELS python)
endif()
