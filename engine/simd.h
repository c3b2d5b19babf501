#pragma once

// Two lanes of doubles for the per-step and per-scan kernels: GCC's and clang's vector
// extension, one SSE2 register on x86-64 (a pair of scalars on a target without vectors).
// Arithmetic is elementwise IEEE 754, so a lane computes exactly what the same scalar
// expression computes; only sums *across* lanes reorder anything, and those are marked where
// they occur.

#include <bit>
#include <cmath>
#include <cstdint>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace saa::engine {

using Double2 = double __attribute__((vector_size(16)));
using Int2 = std::int64_t __attribute__((vector_size(16)));

/// Correctly rounded square root of each lane (sqrtpd), as std::sqrt of each.
[[gnu::always_inline]] inline Double2 Sqrt(Double2 v) {
#if defined(__SSE2__)
  return _mm_sqrt_pd(v);
#else
  return Double2{std::sqrt(v[0]), std::sqrt(v[1])};
#endif
}

/// Lanes where mask is all ones from a, the others from b.
[[gnu::always_inline]] inline Double2 Select(Int2 mask, Double2 a, Double2 b) {
  return std::bit_cast<Double2>((std::bit_cast<Int2>(a) & mask) | (std::bit_cast<Int2>(b) & ~mask));
}

}  // namespace saa::engine
