# saa_add_avoider_plugin(NAME SOURCE...): an avoider plugin, a shared library that
# `saa … --plugin` loads. It compiles against saa::plugin (headers only) and links no saa
# library: its references to saa resolve against the saa executable that loads it. Its own
# symbols are hidden but for the entry point SAA_AVOIDER_PLUGIN defines, so that two plugins,
# or a plugin and saa, never bind to each other's code.
#
# Installed with saa's CMake package (find_package(saa)); used in saa's own tree for its test
# plugins.
function(saa_add_avoider_plugin name)
  if(NOT ARGN)
    message(FATAL_ERROR "saa_add_avoider_plugin(${name}): no sources")
  endif()
  if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
    message(WARNING "saa_add_avoider_plugin(${name}): no CMAKE_BUILD_TYPE, so the plugin is built without optimisation "
                    "and its avoider runs many times slower (its solve times in reports show it): configure with "
                    "-DCMAKE_BUILD_TYPE=Release")
  endif()
  add_library(${name} MODULE ${ARGN})
  target_link_libraries(${name} PRIVATE saa::plugin)
  set_target_properties(${name} PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
endfunction()
