#pragma once

// Two lanes of doubles for the per-step and per-scan kernels: GCC's and clang's vector
// extension, one SSE2 register on x86-64 (a pair of scalars on a target without vectors).
// Arithmetic is elementwise IEEE 754 (no contraction into fused multiply-adds on this
// baseline), so a lane computes exactly what the same scalar expression computes: the kernels
// that use these keep the scalar code's operations and their order in every lane, and so its
// bits.

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>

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

/// Whether every entry of a fixed-size vector of doubles is finite: Eigen's allFinite(),
/// which takes about a hundred instructions for 12 entries, in a fraction of them. x · 0 is 0
/// for finite x and NaN for ±∞ or NaN, and a NaN survives the sum.
template <typename Vector>
[[gnu::always_inline]] inline bool AllFinite(const Vector& v) {
  constexpr int n = static_cast<int>(Vector::SizeAtCompileTime);
  static_assert(n > 0 && n % 2 == 0, "a fixed, even size");
  Double2 acc = {0.0, 0.0};
  for (int i = 0; i < n; i += 2) {
    Double2 pair;
    std::memcpy(&pair, v.data() + i, sizeof pair);  // one unaligned load
    acc += pair * 0.0;
  }
  return acc[0] + acc[1] == 0.0;
}

}  // namespace saa::engine
