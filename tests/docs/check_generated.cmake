# ctest -P script: fails when a generated page in docs/ differs from what saa prints now.
# -DSAA=binary -DARGS="defaults;--markdown" -DEXPECTED=docs/config.md -DOUT=scratch file
execute_process(COMMAND ${SAA} ${ARGS} OUTPUT_FILE ${OUT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "saa ${ARGS} exited ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${OUT} ${EXPECTED} RESULT_VARIABLE differs)
if(differs)
  string(REPLACE ";" " " args "${ARGS}")
  message(FATAL_ERROR "${EXPECTED} differs from `saa ${args}`: regenerate it with\n  build/saa ${args} > ${EXPECTED}")
endif()
