# A program that links saa's libraries from an installed package: find_package(saa) must bring
# every dependency with it (Eigen, nlohmann-json, NLopt, Ipopt, OpenMP, Boost, OpenSSL, Random123).
cmake_minimum_required(VERSION 3.25)
project(saa_consumer LANGUAGES CXX)
find_package(saa 0.8 CONFIG REQUIRED)
add_executable(consumer main.cc all_headers.cc)
target_link_libraries(consumer PRIVATE saa::reports)
target_compile_features(consumer PRIVATE cxx_std_20)
