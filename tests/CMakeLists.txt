include(GoogleTest)

# saa_test(NAME SOURCES... [LIBS ...] [LABELS ...]): one gtest binary, its tests discovered.
function(saa_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main saa_warnings)
  target_compile_definitions(${name} PRIVATE SAA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(labels ${ARG_LABELS})
  if(NOT labels)
    set(labels unit)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${labels}" DISCOVERY_TIMEOUT 60)
endfunction()

saa_test(engine_test
  SOURCES engine/vehicle_test.cc engine/mixer_test.cc engine/controller_test.cc engine/flight_test.cc
          engine/config_test.cc engine/json_input_test.cc engine/rng_test.cc engine/world_test.cc engine/evaluation_test.cc engine/lidar_test.cc engine/detection_test.cc engine/tracking_test.cc
  LIBS saa::engine)
saa_test(engine_allocation_test SOURCES engine/allocation_free_test.cc testing/counting_new.cc LIBS saa::engine)
saa_test(avoiders_test SOURCES avoiders/contract_test.cc avoiders/field_test.cc avoiders/guidance_test.cc
  avoiders/mpc_test.cc avoiders/paper_flight_test.cc avoiders/scenarios_test.cc avoiders/velocity_limit_test.cc
  avoiders/vo_test.cc
  LIBS saa::avoiders)
saa_test(avoiders_allocation_test SOURCES avoiders/allocation_free_test.cc testing/counting_new.cc LIBS saa::avoiders)
saa_test(sampler_test SOURCES sampler/sampler_test.cc LIBS saa::sampler)
saa_test(reports_test SOURCES reports/replay_test.cc reports/statistics_test.cc reports/campaign_test.cc
  reports/output_file_test.cc reports/journal_test.cc LIBS saa::reports)
saa_test(cli_test SOURCES cli/saa_cli_test.cc cli/hardening_test.cc LIBS nlohmann_json::nlohmann_json LABELS cli)
target_compile_definitions(cli_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_test saa)
