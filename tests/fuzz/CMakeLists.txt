# libFuzzer targets (clang only: configure with the fuzz preset). Each links the library it
# exercises; the whole build is instrumented with -fsanitize=fuzzer-no-link by SaaWarnings.
foreach(target fuzz_config fuzz_report fuzz_journal)
  add_executable(${target} ${target}.cc)
  target_link_libraries(${target} PRIVATE saa::reports saa::sampler saa::avoiders saa::engine saa_warnings)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
endforeach()
