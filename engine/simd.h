#pragma once

// Two lanes of doubles for the per-step and per-scan kernels: GCC's and clang's vector
// extension, one SSE2 register on x86-64 (a pair of scalars on a target without vectors).
// Arithmetic is elementwise IEEE 754 (no contraction into fused multiply-adds on this
// baseline), so a lane computes exactly what the same scalar expression computes: the kernels
// that use these keep the scalar code's operations and their order in every lane, and so its
// bits.

#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <type_traits>

#if defined(__AVX__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace saa::engine {

using Double2 = double __attribute__((vector_size(16)));
using Int2 = std::int64_t __attribute__((vector_size(16)));
/// Four lanes: one AVX register in a build for AVX2 (SAA_SIMD). Without AVX the compiler
/// emulates them element by element, several times slower than two Double2: kernels use them
/// only under `#if defined(__AVX__)`.
using Double4 = double __attribute__((vector_size(32)));
using Int4 = std::int64_t __attribute__((vector_size(32)));

/// The integer vector of a double vector's lanes, and how many there are.
template <typename V>
struct Lanes;
template <>
struct Lanes<double> {
  using Int = std::int64_t;
  static constexpr int kCount = 1;
};
template <>
struct Lanes<Double2> {
  using Int = Int2;
  static constexpr int kCount = 2;
};
template <>
struct Lanes<Double4> {
  using Int = Int4;
  static constexpr int kCount = 4;
};

/// Correctly rounded square root of each lane (sqrtpd), as std::sqrt of each.
[[gnu::always_inline]] inline Double2 Sqrt(Double2 v) {
#if defined(__SSE2__)
  return _mm_sqrt_pd(v);
#else
  return Double2{std::sqrt(v[0]), std::sqrt(v[1])};
#endif
}

/// Correctly rounded square root of each of four lanes (vsqrtpd; without AVX, lane by lane).
[[gnu::always_inline]] inline Double4 Sqrt(Double4 v) {
#if defined(__AVX__)
  return _mm256_sqrt_pd(v);
#else
  return Double4{std::sqrt(v[0]), std::sqrt(v[1]), std::sqrt(v[2]), std::sqrt(v[3])};
#endif
}

/// Lanes where mask is all ones from a, the others from b.
template <typename V>
[[gnu::always_inline]] inline V Select(typename Lanes<V>::Int mask, V a, V b) {
  using I = typename Lanes<V>::Int;
  return std::bit_cast<V>((std::bit_cast<I>(a) & mask) | (std::bit_cast<I>(b) & ~mask));
}

/// Whether |v| <= limit in every lane (false for a NaN lane): one compare and one movemask,
/// where a loop over the lanes would store the register and load its lanes back one by one.
template <typename V>
[[gnu::always_inline]] inline bool AllLanesAbsAtMost(V v, double limit) {
  using I = typename Lanes<V>::Int;
  const V magnitude = std::bit_cast<V>(std::bit_cast<I>(v) & std::numeric_limits<std::int64_t>::max());
  const I within = magnitude <= limit;
#if defined(__AVX__)
  if constexpr (Lanes<V>::kCount == 4) return _mm256_movemask_pd(std::bit_cast<__m256d>(within)) == 0xF;
#endif
#if defined(__SSE2__)
  if constexpr (Lanes<V>::kCount == 2) return _mm_movemask_pd(std::bit_cast<__m128d>(within)) == 0x3;
#endif
  bool all = true;
  for (int i = 0; i < Lanes<V>::kCount; ++i) all = all && within[i] != 0;
  return all;
}

/// Whether any lane of a comparison's mask (all ones or zero per lane; a plain integer for one
/// lane) is set: one movemask, where a loop over the lanes would store and reload them.
template <typename I>
[[gnu::always_inline]] inline bool AnyLane(I mask) {
  if constexpr (std::is_integral_v<I>) {
    return mask != 0;
  } else {
#if defined(__AVX__)
    if constexpr (sizeof(I) == 32) return _mm256_movemask_pd(std::bit_cast<__m256d>(mask)) != 0;
#endif
#if defined(__SSE2__)
    if constexpr (sizeof(I) == 16) return _mm_movemask_pd(std::bit_cast<__m128d>(mask)) != 0;
#endif
    bool any = false;
    for (std::size_t i = 0; i < sizeof(I) / sizeof(std::int64_t); ++i) any = any || mask[i] != 0;
    return any;
  }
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
