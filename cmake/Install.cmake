# cmake --install: the headers, the library, the fibreflow command and a CMake
# package, so that a project can
#
#   find_package(fibreflow 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE fibreflow::fibreflow)
#
# (docs/library.md). The library is static: its private dependencies
# (toml++, SUNDIALS, Boost, MPI) are link dependencies of the package, found
# again by fibreflowConfig.cmake.
include(CMakePackageConfigHelpers)

# The library is fibreflow::fibreflow, the command fibreflow::command.
set_target_properties(fibreflow PROPERTIES EXPORT_NAME command)

install(TARGETS fibreflow_core fibreflow
        EXPORT fibreflowTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/fibreflow
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.hpp")
install(FILES ${PROJECT_BINARY_DIR}/generated/fibreflow/version.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/fibreflow)

set(FIBREFLOW_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/fibreflow)
install(EXPORT fibreflowTargets NAMESPACE fibreflow:: FILE fibreflowTargets.cmake
        DESTINATION ${FIBREFLOW_CMAKE_DIR})
set(FIBREFLOW_WITH_MPI ${MPI_CXX_FOUND})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/fibreflowConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/fibreflowConfig.cmake
                              INSTALL_DESTINATION ${FIBREFLOW_CMAKE_DIR}
                              PATH_VARS CMAKE_INSTALL_BINDIR)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/fibreflowConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/fibreflowConfig.cmake
              ${PROJECT_BINARY_DIR}/fibreflowConfigVersion.cmake
        DESTINATION ${FIBREFLOW_CMAKE_DIR})
