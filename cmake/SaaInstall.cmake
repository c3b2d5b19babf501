# `cmake --install build --prefix P`: bin/saa, the public headers in include/saa, the static
# libraries in lib, and the CMake package in lib/cmake/saa, so that another project's
# find_package(saa CONFIG REQUIRED) gives saa::engine, saa::avoiders, saa::sampler, saa::runner,
# saa::reports, saa::plugin (for avoider plugins), saa::saa (the executable) and
# saa_add_avoider_plugin().
include(CMakePackageConfigHelpers)
set(SAA_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/saa)

install(TARGETS saa_engine EXPORT saaTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  FILE_SET HEADERS DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/saa
  FILE_SET generated_headers DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/saa)
install(TARGETS saa saa_avoiders saa_sampler saa_runner saa_reports saa_plugin
  EXPORT saaTargets
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  FILE_SET HEADERS DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/saa)
install(EXPORT saaTargets NAMESPACE saa:: DESTINATION ${SAA_INSTALL_CMAKEDIR})

configure_package_config_file(cmake/saaConfig.cmake.in ${PROJECT_BINARY_DIR}/saaConfig.cmake
  INSTALL_DESTINATION ${SAA_INSTALL_CMAKEDIR})
# A plugin must be built against the very saa that loads it (checked at load), and 0.x
# releases change the ABI at will: only the same minor version is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/saaConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/saaConfig.cmake ${PROJECT_BINARY_DIR}/saaConfigVersion.cmake cmake/saaPlugin.cmake
  DESTINATION ${SAA_INSTALL_CMAKEDIR})
