# The saa command: one small function per subcommand (cli/*.cc), dispatched by main.cc.
add_executable(saa main.cc common.cc campaign.cc config.cc flight.cc model.cc reference.cc sweep.cc verdicts.cc)
target_link_libraries(saa PRIVATE saa::pages saa::reports saa::runner saa::sampler saa::avoiders saa::engine CLI11::CLI11
  OpenMP::OpenMP_CXX saa_warnings)
target_include_directories(saa PRIVATE ${PROJECT_SOURCE_DIR})
# The executable lives at build/saa, as the README says.
set_target_properties(saa PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# Plugins (--plugin LIB.so) resolve their references to saa's engine and registry against this
# executable: it exports its symbols (-rdynamic). Code generation is unchanged.
set_target_properties(saa PROPERTIES ENABLE_EXPORTS ON)
if(TARGET saa_runner_mpi)
  target_link_libraries(saa PRIVATE saa::runner_mpi)
  target_compile_definitions(saa PRIVATE SAA_WITH_MPI=1)
endif()
