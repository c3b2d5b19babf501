cmake_minimum_required(VERSION 3.25)
project(saa VERSION 0.1.0 DESCRIPTION "Sense-and-avoid safety campaigns for piloted quadrotors" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(SAA_WERROR "Treat compiler warnings as errors" OFF)
set(SAA_SANITIZE "" CACHE STRING "Sanitizers to build with, e.g. address;undefined")
option(SAA_BUILD_TESTS "Build the test suite" ON)
option(SAA_BUILD_BENCH "Build the benchmarks" ON)

include(cmake/SaaWarnings.cmake)

# Every dependency comes from a Debian -dev package, found by its own CMake config or pkg-config.
find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt 2.7 REQUIRED CONFIG)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(nlohmann_json 3.11 REQUIRED CONFIG)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CLI11 2.1 REQUIRED CONFIG)
find_package(Boost 1.74 REQUIRED)  # Boost.Math: beta and binomial quantiles for the statistics
# Random123 (librandom123-dev) is header-only and ships no CMake config.
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
add_library(Random123::Random123 INTERFACE IMPORTED)
target_include_directories(Random123::Random123 SYSTEM INTERFACE ${RANDOM123_INCLUDE_DIR})

add_subdirectory(engine)
add_subdirectory(avoiders)
add_subdirectory(sampler)
add_subdirectory(reports)
add_subdirectory(cli)

if(SAA_BUILD_TESTS)
  find_package(GTest REQUIRED CONFIG)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SAA_BUILD_BENCH)
  find_package(benchmark REQUIRED CONFIG)
  add_subdirectory(bench)
endif()
