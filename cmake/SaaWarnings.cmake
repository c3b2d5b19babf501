# saa_warnings: the project's warning and code-generation flags, linked PRIVATE into every
# target we compile.
add_library(saa_warnings INTERFACE)
target_compile_options(saa_warnings INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion -Wnon-virtual-dtor
  -Wold-style-cast -Woverloaded-virtual -Wnull-dereference -Wimplicit-fallthrough)
# GCC and clang note that a four-lane vector passed by value has another ABI with AVX than
# without. The engine's are only passed between inline functions of one translation unit, never
# across a library boundary, so the note does not apply.
target_compile_options(saa_warnings INTERFACE -Wno-psabi)
# Nothing reads errno after a math call, so sqrt and friends need not set it: sqrt becomes one
# instruction instead of a call guarded by a branch. Results are unchanged (no -ffast-math:
# no reassociation, no contraction, NaN and infinities as IEEE 754 has them).
target_compile_options(saa_warnings INTERFACE -fno-math-errno)
# The instruction set (SAA_SIMD). AVX2 is taken without FMA: a fused multiply-add rounds once
# where a multiply and an add round twice, so it would change results in the last bits. Without
# it every operation, and every operation's order, is that of the x86-64 baseline, and so are the
# results; the gain is the VEX encoding (three operands, fewer register copies) and Eigen's
# four-lane packets where it uses them.
if(NOT SAA_SIMD MATCHES "^(auto|sse2|avx2)$")
  message(FATAL_ERROR "SAA_SIMD is '${SAA_SIMD}': it must be auto, sse2 or avx2")
endif()
set(SAA_SIMD_RESOLVED sse2)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  if(SAA_SIMD STREQUAL "auto")
    include(CheckCXXSourceRuns)
    set(CMAKE_REQUIRED_QUIET ON)
    check_cxx_source_runs([[
      int main() { __builtin_cpu_init(); return __builtin_cpu_supports("avx2") ? 0 : 1; }
    ]] SAA_HOST_HAS_AVX2)
    unset(CMAKE_REQUIRED_QUIET)
    if(SAA_HOST_HAS_AVX2)
      set(SAA_SIMD_RESOLVED avx2)
    endif()
  else()
    set(SAA_SIMD_RESOLVED ${SAA_SIMD})
  endif()
elseif(SAA_SIMD STREQUAL "avx2")
  message(FATAL_ERROR "SAA_SIMD=avx2 needs an x86-64 target; this one is ${CMAKE_SYSTEM_PROCESSOR}")
endif()
if(SAA_SIMD_RESOLVED STREQUAL "avx2")
  target_compile_options(saa_warnings INTERFACE -mavx2 -mno-fma)
  target_compile_definitions(saa_warnings INTERFACE SAA_SIMD_AVX2=1)
endif()
message(STATUS "saa: code for ${SAA_SIMD_RESOLVED} (SAA_SIMD=${SAA_SIMD})")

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
