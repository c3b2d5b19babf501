add_executable(engine_bench engine_bench.cc)
target_link_libraries(engine_bench PRIVATE saa::engine benchmark::benchmark saa_warnings)
add_executable(perception_bench perception_bench.cc)
target_link_libraries(perception_bench PRIVATE saa::engine benchmark::benchmark saa_warnings)
