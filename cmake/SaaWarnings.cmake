# saa_warnings: the project's warning flags, linked PRIVATE into every target we compile.
add_library(saa_warnings INTERFACE)
target_compile_options(saa_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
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
