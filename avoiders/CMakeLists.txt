add_library(saa_avoiders conformance.cc conformance_cases.cc field.cc guidance.cc mpc.cc plugins.cc registry.cc velocity_limit.cc vo.cc)
add_library(saa::avoiders ALIAS saa_avoiders)
# Installed: the contract and registry, the plugin author's header and the loader. The built-in
# avoiders' own headers are not: a program makes them by name (MakeAvoider).
target_sources(saa_avoiders PUBLIC FILE_SET HEADERS BASE_DIRS ${PROJECT_SOURCE_DIR}
  FILES avoider.h conformance.h conformance_cases.h plugin.h plugins.h)
target_link_libraries(saa_avoiders PUBLIC saa::engine
  PRIVATE NLopt::nlopt PkgConfig::IPOPT OpenSSL::Crypto ${CMAKE_DL_LIBS} $<BUILD_INTERFACE:saa_warnings>)
set_target_properties(saa_avoiders PROPERTIES EXPORT_NAME avoiders)

# What a plugin compiles against: the headers and their header-only dependencies, no library.
# A plugin's references to saa resolve against the `saa` executable that loads it.
add_library(saa_plugin INTERFACE)
add_library(saa::plugin ALIAS saa_plugin)
target_link_libraries(saa_plugin INTERFACE Eigen3::Eigen nlohmann_json::nlohmann_json Random123::Random123)
target_include_directories(saa_plugin INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/saa>)
target_compile_features(saa_plugin INTERFACE cxx_std_20)
set_target_properties(saa_plugin PROPERTIES EXPORT_NAME plugin)
