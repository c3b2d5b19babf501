include(GoogleTest)

# testing::TempDir() for every test: a directory of this build's own, so that two builds' suites
# (the ci and sanitizer trees, two checkouts) never share a file name, and nothing is left in /tmp.
set(SAA_TEST_TMPDIR ${CMAKE_CURRENT_BINARY_DIR}/tmp)
file(MAKE_DIRECTORY ${SAA_TEST_TMPDIR})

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
  gtest_discover_tests(${name} TEST_FILTER "-*Statistical.*" DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS ${label} ENVIRONMENT TEST_TMPDIR=${SAA_TEST_TMPDIR})
  gtest_discover_tests(${name} TEST_FILTER "*Statistical.*" DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS statistical ENVIRONMENT TEST_TMPDIR=${SAA_TEST_TMPDIR})
endfunction()

saa_test(engine_test
  SOURCES engine/vehicle_test.cc engine/mixer_test.cc engine/controller_test.cc engine/flight_test.cc
          engine/config_test.cc engine/json_input_test.cc engine/rng_test.cc engine/world_test.cc engine/evaluation_test.cc engine/lidar_test.cc engine/detection_test.cc engine/tracking_test.cc engine/trig_test.cc engine/simd_test.cc engine/vehicle_lanes_test.cc
  LIBS saa::engine)
saa_test(engine_allocation_test SOURCES engine/allocation_free_test.cc testing/counting_new.cc LIBS saa::engine)
saa_test(avoiders_test SOURCES avoiders/contract_test.cc avoiders/conformance_test.cc avoiders/registry_test.cc avoiders/field_test.cc avoiders/guidance_test.cc
  avoiders/mpc_test.cc avoiders/paper_flight_test.cc avoiders/scenarios_test.cc avoiders/velocity_limit_test.cc
  avoiders/vo_test.cc
  LIBS saa::avoiders)
saa_test(avoiders_allocation_test SOURCES avoiders/allocation_free_test.cc testing/counting_new.cc LIBS saa::avoiders)
saa_test(sampler_test SOURCES sampler/sampler_test.cc sampler/sweep_test.cc LIBS saa::sampler)
saa_test(model_test SOURCES sampler/model_test.cc LIBS saa::sampler)
saa_test(estimate_test SOURCES sampler/estimate_test.cc LIBS saa::sampler)
saa_test(mixture_test SOURCES sampler/mixture_test.cc LIBS saa::sampler)
saa_test(falsify_test SOURCES sampler/falsify_test.cc LIBS saa::sampler)
saa_test(runner_test SOURCES runner/output_file_test.cc runner/journal_test.cc runner/executor_test.cc runner/record_test.cc
  runner/ranges_test.cc runner/cause_test.cc
  LIBS saa::reports)
# The MPI executor, run by runner_test under mpirun and held against this process's threads.
if(TARGET saa_runner_mpi)
  add_executable(mpi_probe runner/mpi_probe.cc)
  target_include_directories(mpi_probe PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(mpi_probe PRIVATE saa::runner_mpi saa::avoiders saa_warnings)
  add_dependencies(runner_test mpi_probe)
  target_compile_definitions(runner_test PRIVATE SAA_MPIEXEC="${MPIEXEC_EXECUTABLE}" SAA_MPI_PROBE="$<TARGET_FILE:mpi_probe>")
endif()
saa_test(reports_test SOURCES reports/replay_test.cc reports/statistics_test.cc reports/campaign_test.cc
  reports/merge_test.cc reports/config_doc_test.cc reports/verdict_test.cc reports/sensitivity_test.cc reports/sweep_test.cc
  LIBS saa::reports)
saa_test(pages_test SOURCES pages/pages_test.cc LIBS saa::pages)
saa_test(cli_test SOURCES cli/saa_cli_test.cc cli/hardening_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_test saa)
saa_test(cli_estimate_test SOURCES cli/estimate_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_estimate_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_estimate_test saa)
saa_test(cli_cluster_test SOURCES cli/cluster_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_cluster_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
if(TARGET saa_runner_mpi)
  target_compile_definitions(cli_cluster_test PRIVATE SAA_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
add_dependencies(cli_cluster_test saa)
saa_test(cli_falsify_test SOURCES cli/falsify_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_falsify_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_falsify_test saa)

saa_test(cli_sweep_test SOURCES cli/sweep_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_sweep_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
if(TARGET saa_runner_mpi)
  target_compile_definitions(cli_sweep_test PRIVATE SAA_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
add_dependencies(cli_sweep_test saa)

saa_test(cli_pages_test SOURCES cli/pages_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_pages_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_pages_test saa)

# Generated reference pages must match the code that generates them.
foreach(page "config.md;defaults;--markdown" "schemas/config.schema.json;defaults;--schema" "commands.md;commands;--markdown")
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
          ${CMAKE_CURRENT_BINARY_DIR}/schema_outputs $<TARGET_FILE:brake_and_turn>)
set_tests_properties(docs.outputs_match_their_schemas PROPERTIES LABELS docs)
add_test(NAME docs.relative_links_resolve COMMAND ${SAA_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_links.py ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.relative_links_resolve PROPERTIES LABELS docs)
# Every current figure in one dated, regenerable block; no undated or repeated figure elsewhere.
add_test(NAME docs.figures_have_one_dated_source COMMAND ${SAA_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_figures.py ${PROJECT_SOURCE_DIR})
add_test(NAME docs.figure_checker_catches_each_rule COMMAND ${SAA_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_figures.py --self-test)
set_tests_properties(docs.figures_have_one_dated_source docs.figure_checker_catches_each_rule PROPERTIES LABELS docs)

# The pages in a real browser: Debian's chromium, chromium-driver and python3-selenium, which
# scripts/bootstrap installs for the ci preset (label browser).
add_test(NAME browser.pages_draw_in_chromium
  COMMAND ${SAA_SYSTEM_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/pages/browser_test.py $<TARGET_FILE:saa> ${CMAKE_CURRENT_BINARY_DIR}/browser)
set_tests_properties(browser.pages_draw_in_chromium PROPERTIES LABELS browser TIMEOUT 600)

# The Slurm recipes of examples/cluster under a real single-node Slurm (Debian's slurm-wlm and
# munge, which scripts/bootstrap installs for the ci preset; skipped where they are absent).
add_test(NAME cluster.slurm_recipes_run_under_slurm
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cluster/slurm_test.sh $<TARGET_FILE:saa> ${CMAKE_CURRENT_BINARY_DIR}/slurm)
set_tests_properties(cluster.slurm_recipes_run_under_slurm PROPERTIES LABELS "cli;slurm" SKIP_RETURN_CODE 77 TIMEOUT 600
                     RUN_SERIAL TRUE)

# Avoider plugins, built as a user builds one (saa_add_avoider_plugin): the example of
# examples/avoider_plugin, avoiders that each break one property of the contract, and
# libraries the loader must refuse. The CLI tests load them into saa with --plugin.
saa_test(cli_plugin_test SOURCES cli/plugin_test.cc LIBS nlohmann_json::nlohmann_json LABEL cli)
target_compile_definitions(cli_plugin_test PRIVATE SAA_BINARY="$<TARGET_FILE:saa>")
add_dependencies(cli_plugin_test saa)
set(saa_example_plugin_dir ${PROJECT_SOURCE_DIR}/examples/avoider_plugin)
function(saa_test_plugin name source)
  saa_add_avoider_plugin(${name} ${source})
  target_include_directories(${name} PRIVATE ${saa_example_plugin_dir})
  target_compile_definitions(${name} PRIVATE ${ARGN})
  target_link_libraries(${name} PRIVATE saa_warnings)
  set_target_properties(${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/plugins)
  add_dependencies(cli_plugin_test ${name})
endfunction()
saa_test_plugin(brake_and_turn ${saa_example_plugin_dir}/plugin.cc)
saa_test_plugin(broken plugins/broken_avoiders.cc)
saa_test_plugin(faults plugins/realistic_faults.cc)
foreach(bad CLASH DEFAULTS)
  string(TOLOWER ${bad} lower)
  saa_test_plugin(bad_${lower} plugins/bad_plugins.cc SAA_BAD_${bad})
endforeach()
foreach(bad NO_ENTRY ABI VERSION)
  string(TOLOWER ${bad} lower)
  saa_test_plugin(bad_${lower} plugins/foreign_plugins.cc SAA_BAD_${bad})
endforeach()
target_compile_definitions(cli_plugin_test PRIVATE SAA_PLUGIN_DIR="${CMAKE_CURRENT_BINARY_DIR}/plugins")

# The Python package (pytest from python3-pytest), held against the saa executable's outputs.
if(TARGET saa_python)
  add_test(NAME python.package COMMAND ${SAA_SYSTEM_PYTHON} -m pytest -q -p no:cacheprovider
    --basetemp=${SAA_TEST_TMPDIR}/pytest ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.package PROPERTIES LABELS python TIMEOUT 600 ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SAA_BINARY=$<TARGET_FILE:saa>;SAA_PLUGIN_DIR=${CMAKE_CURRENT_BINARY_DIR}/plugins;SAA_BUILD_DIR=${PROJECT_BINARY_DIR};PYTHONDONTWRITEBYTECODE=1")
endif()

# The installed CMake package, used from outside the tree (label install; builds two small
# projects, so it needs the whole build first).
add_test(NAME install.package_builds_and_runs_the_example_plugin
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(install.package_builds_and_runs_the_example_plugin PROPERTIES LABELS install TIMEOUT 600)
