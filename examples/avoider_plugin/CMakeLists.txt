# An avoider plugin, built out of saa's tree against an installed saa:
#
#   cmake -S examples/avoider_plugin -B build-plugin -DCMAKE_PREFIX_PATH=/where/saa/is/installed
#   cmake --build build-plugin
#   saa check-avoider brake_and_turn --plugin build-plugin/libbrake_and_turn.so
#   saa campaign --plugin build-plugin/libbrake_and_turn.so --avoiders none,guidance,brake_and_turn
cmake_minimum_required(VERSION 3.25)
project(brake_and_turn_plugin LANGUAGES CXX)

# Optimised unless asked otherwise: an avoider runs tens of thousands of times per campaign, and
# Eigen without optimisation is some 30 times slower.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# saa's CMake package finds saa's own dependencies (Eigen, nlohmann-json, …) and defines
# saa_add_avoider_plugin(), which builds a shared library against saa's headers (saa::plugin).
find_package(saa 0.8 CONFIG REQUIRED)

saa_add_avoider_plugin(brake_and_turn plugin.cc)
target_compile_options(brake_and_turn PRIVATE -Wall -Wextra -Wpedantic)
