include(GoogleTest)

# saa_test(NAME SOURCES... [LIBS ...] [LABEL label]): one gtest binary, its tests discovered
# with that label (default unit). Tests named *Statistical.* get the label "statistical"
# instead: slow statistical checks that `ctest -L statistical` runs apart (CI runs them all).
function(saa_test name)
  cmake_parse_arguments(ARG "" "LABEL" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main saa_warnings)
  target_compile_definitions(${name} PRIVATE SAA_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(label ${ARG_LABEL})
  if(NOT label)
    set(label unit)
  endif()
  # One label per discovery: a list of labels does not survive gtest_discover_tests.
  gtest_discover_tests(${name} TEST_FILTER "-*Statistical.*" PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
  gtest_discover_tests(${name} TEST_FILTER "*Statistical.*" PROPERTIES LABELS statistical DISCOVERY_TIMEOUT 60)
endfunction()

saa_test(engine_test
  SOURCES engine/vehicle_test.cc engine/mixer_test.cc engine/controller_test.cc engine/flight_test.cc
          engine/config_test.cc engine/json_input_test.cc engine/rng_test.cc engine/world_test.cc engine/evaluation_test.cc engine/lidar_test.cc engine/detection_test.cc engine/tracking_test.cc engine/trig_test.cc
  LIBS saa::engine)
saa_test(engine_allocation_test SOURCES engine/allocation_free_test.cc testing/counting_new.cc LIBS saa::engine)
saa_test(avoiders_test SOURCES avoiders/contract_test.cc avoiders/field_test.cc avoiders/guidance_test.cc
  avoiders/mpc_test.cc avoiders/paper_flight_test.cc avoiders/scenarios_test.cc avoiders/velocity_limit_test.cc
  avoiders/vo_test.cc
  LIBS saa::avoiders)
saa_test(avoiders_allocation_test SOURCES avoiders/allocation_free_test.cc testing/counting_new.cc LIBS saa::avoiders)
saa_test(sampler_test SOURCES sampler/sampler_test.cc LIBS saa::sampler)
saa_test(model_test SOURCES sampler/model_test.cc LIBS saa::sampler)
saa_test(estimate_test SOURCES sampler/estimate_test.cc LIBS saa::sampler)
saa_test(falsify_test SOURCES sampler/falsify_test.cc LIBS saa::sampler)
saa_test(reports_test SOURCES reports/replay_test.cc reports/statistics_test.cc reports/campaign_test.cc
  reports/output_file_test.cc reports/journal_test.cc reports/config_doc_test.cc LIBS saa::reports)
saa_test(cli_test SOURCES cli/saa_cli_test.cc cli/hardening_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_test saa)
saa_test(cli_estimate_test SOURCES cli/estimate_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_estimate_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_estimate_test saa)
saa_test(cli_falsify_test SOURCES cli/falsify_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_falsify_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_falsify_test saa)

# Generated reference pages must match the code that generates them.
foreach(page "config.md;defaults;--markdown" "schemas/config.schema.json;defaults;--schema")
  list(GET page 0 file)
  list(SUBLIST page 1 -1 args)
  string(MAKE_C_IDENTIFIER "${file}" id)
  add_test(NAME docs.${id}_is_generated
    COMMAND ${CMAKE_COMMAND} -DSAA=$<TARGET_FILE:saa> "-DARGS=${args}" -DEXPECTED=${PROJECT_SOURCE_DIR}/docs/${file}
            -DOUT=${CMAKE_CURRENT_BINARY_DIR}/${id}.generated -P ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_generated.cmake)
  set_tests_properties(docs.${id}_is_generated PROPERTIES LABELS docs)
endforeach()

# Every document saa writes or reads validates against its schema in docs/schemas/, and the
# schemas reject broken ones (Debian's python3-jsonschema, draft 2020-12).
find_program(SAA_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
add_test(NAME docs.outputs_match_their_schemas
  COMMAND ${SAA_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/docs/validate_outputs.py $<TARGET_FILE:saa> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/schema_outputs)
set_tests_properties(docs.outputs_match_their_schemas PROPERTIES LABELS docs)
add_test(NAME docs.relative_links_resolve COMMAND ${SAA_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_links.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.relative_links_resolve PROPERTIES LABELS docs)
