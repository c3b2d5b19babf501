cmake_minimum_required(VERSION 3.25)
project(saa VERSION 0.8.1 DESCRIPTION "Sense-and-avoid safety campaigns for piloted quadrotors" LANGUAGES CXX)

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
option(SAA_PYTHON "Build the Python package saa (pybind11-dev, python3-numpy)" OFF)
option(SAA_FUZZ "Build the libFuzzer targets (clang; see the fuzz preset)" OFF)
# The instruction set the code is generated for (docs/performance.md, "Instruction set"):
# sse2 is x86-64's baseline and runs on any x86-64 processor; avx2 adds AVX2 without FMA, which
# gives the same results to the bit and runs about 5 % faster; auto is avx2 when the processor
# building saa has AVX2, else sse2. A build for avx2 refuses to start on a processor without it.
set(SAA_SIMD auto CACHE STRING "Instruction set: auto, sse2 or avx2")
set_property(CACHE SAA_SIMD PROPERTY STRINGS auto sse2 avx2)
if(SAA_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "SAA_FUZZ needs clang (libFuzzer): configure with the fuzz preset")
endif()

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
find_package(OpenSSL 3 REQUIRED COMPONENTS Crypto)  # SHA-256 of plugin files, as sha256sum prints it
# MPI is optional: without it saa builds and runs everywhere but under mpirun.
option(SAA_MPI "Build MPI campaigns when MPI is found" ON)
if(SAA_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)  # the C API, called from C++: no deprecated C++ bindings
  find_package(MPI COMPONENTS CXX)
endif()
if(MPI_CXX_FOUND)
  message(STATUS "saa: MPI ${MPI_CXX_VERSION} found: mpirun -n K saa campaign spreads campaigns over ranks")
else()
  message(STATUS "saa: building without MPI (install libopenmpi-dev for mpirun -n K saa campaign); --shard and saa merge still work")
endif()
# Random123 (librandom123-dev) is header-only and ships no CMake config.
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
add_library(Random123::Random123 INTERFACE IMPORTED)
target_include_directories(Random123::Random123 SYSTEM INTERFACE ${RANDOM123_INCLUDE_DIR})

# The Python package is a shared module that links the static libraries: they are then built
# position-independent, without semantic interposition so that calls within the engine inline as
# they do in the executable.
if(SAA_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-fno-semantic-interposition)
  endif()
endif()

include(GNUInstallDirs)
# The headers of this saa version, for plugins to check against (installed as engine/version.h).
configure_file(cmake/version.h.in ${PROJECT_BINARY_DIR}/include/engine/version.h @ONLY)
include(cmake/saaPlugin.cmake)

add_subdirectory(engine)
add_subdirectory(avoiders)
add_subdirectory(sampler)
add_subdirectory(runner)
add_subdirectory(reports)
add_subdirectory(pages)
add_subdirectory(cli)
if(SAA_PYTHON)
  add_subdirectory(python)
endif()
include(cmake/SaaInstall.cmake)

if(SAA_BUILD_TESTS)
  find_package(GTest REQUIRED CONFIG)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SAA_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
if(SAA_BUILD_BENCH)
  find_package(benchmark REQUIRED CONFIG)
  add_subdirectory(bench)
endif()
