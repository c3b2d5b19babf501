# saa_warnings: the project's warning and code-generation flags, linked PRIVATE into every
# target we compile.
add_library(saa_warnings INTERFACE)
target_compile_options(saa_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
# Nothing reads errno after a math call, so sqrt and friends need not set it: sqrt becomes one
# instruction instead of a call guarded by a branch. Results are unchanged (no -ffast-math:
# no reassociation, no contraction, NaN and infinities as IEEE 754 has them).
target_compile_options(saa_warnings INTERFACE -fno-math-errno)
if(SAA_WERROR)
  target_compile_options(saa_warnings INTERFACE -Werror)
endif()
if(SAA_SANITIZE)
  string(REPLACE ";" "," _saa_san "${SAA_SANITIZE}")
  target_compile_options(saa_warnings INTERFACE -fsanitize=${_saa_san} -fno-omit-frame-pointer
    -fno-sanitize-recover=all)
  target_link_options(saa_warnings INTERFACE -fsanitize=${_saa_san})
endif()
if(SAA_FUZZ)
  # Coverage instrumentation for libFuzzer in every library; the fuzz targets add the driver.
  target_compile_options(saa_warnings INTERFACE -fsanitize=fuzzer-no-link)
endif()
