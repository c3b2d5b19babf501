#pragma once

// Trigonometry on the simulation's per-step path. libm's sincos costs about 10 ns here and the
// integrator needs the attitude's sines and cosines at four RK4 stages of every 1 ms step; these
// routines give the same values to within rounding (tests/engine/trig_test.cc measures them
// against long double over their whole input range) at a fraction of the cost.

#include <bit>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "engine/simd.h"

namespace saa::engine {

/// sin and cos of one angle, together.
struct SinCos {
  double sin = 0.0;
  double cos = 1.0;
};

/// libm's sin and cos (one sincos call).
inline SinCos SinCosOf(double angle_rad) { return {std::sin(angle_rad), std::cos(angle_rad)}; }

/// Beyond this |x| FastSinCos hands over to libm: the quadrant count stays below 2¹⁹, so each
/// product in the three-part reduction is exact.
inline constexpr double kFastSinCosMaxRad = 524288.0;  // 2¹⁹

namespace trig_internal {

/// FastSinCos's arithmetic, for one angle (T = double) or two (T = Double2, each lane the same
/// operations, so the same bits): Cody–Waite reduction by π/2, then fdlibm's kernels on the
/// remainder r. t = 1.5 · 2⁵² + n keeps the quadrant count n in its low bits.
template <typename T>
struct Reduced {
  T t, n, sin_r, cos_r;
};
template <typename T>
[[gnu::always_inline]] inline Reduced<T> ReduceAndKernels(T x) {
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;  // first 33 bits of π/2
  constexpr double kPio2_2 = 6.07710050630396597660e-11;  // next 33 bits
  constexpr double kPio2_3 = 2.02226624871116645580e-21;  // next 33 bits
  constexpr double kRound = 6755399441055744.0;           // 1.5 · 2⁵²: adding it rounds to an integer
  const T t = x * kTwoOverPi + kRound;
  const T n = t - kRound;                                  // nearest integer, ties to even
  const T r = ((x - n * kPio2_1) - n * kPio2_2) - n * kPio2_3;  // x − n π/2, |r| ≤ π/4 (+ε)
  const T z = r * r;
  // fdlibm __kernel_sin (y = 0) and __kernel_cos (y = 0).
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const T z2 = z * z;
  const T ps = S2 + z * S3 + z2 * (S4 + z * S5 + z2 * S6);
  const T sin_r = r + (z * r) * (S1 + z * ps);
  const T pc = z * ((C1 + z * C2) + z2 * ((C3 + z * C4) + z2 * (C5 + z * C6)));
  const T hz = 0.5 * z, w = 1.0 - hz;
  const T cos_r = w + (((1.0 - w) - hz) + z * pc);
  return {t, n, sin_r, cos_r};
}

/// The angle-addition formulas: sin(a + d) and cos(a + d) from sin a, cos a, sin d and
/// cos d − 1, for T = double or Double2.
template <typename T>
[[gnu::always_inline]] inline void AddAngle(T a_sin, T a_cos, T sin_d, T cos_d_minus_1, T& sin, T& cos) {
  sin = a_sin + (a_sin * cos_d_minus_1 + a_cos * sin_d);
  cos = a_cos + (a_cos * cos_d_minus_1 - a_sin * sin_d);
}

/// AddAngle with the short series of d (|d| ≤ kShortSeriesMaxRad).
template <typename T>
[[gnu::always_inline]] inline void ShortSeriesSum(T a_sin, T a_cos, T d, T& sin, T& cos) {
  // Truncation below d⁷/7! and d⁶/6! < 1e-19: what an RK4 stage at ordinary body rates needs.
  const T d2 = d * d;
  AddAngle(a_sin, a_cos, d + (d * d2) * (-1.0 / 6 + d2 * (1.0 / 120)), d2 * (-0.5 + d2 * (1.0 / 24)), sin, cos);
}

}  // namespace trig_internal

/// sin and cos of x, within about one ulp of the exact values (and of libm), for any finite x.
/// Cody–Waite reduction by π/2 in three 33-bit parts, then the minimax kernels of fdlibm
/// (Sun Microsystems, 1993: k_sin.c, k_cos.c, whose coefficients these are) on [−π/4, π/4].
/// Inline and branch-light, so the three Euler angles of a step overlap: 7.2 ns against libm's
/// 10.5 in bench/trig_bench.cc on the development VM, and less inside the step.
[[gnu::always_inline]] inline SinCos FastSinCos(double x) {
  if (!(std::abs(x) <= kFastSinCosMaxRad)) return SinCosOf(x);  // also NaN and ±∞
  const trig_internal::Reduced<double> k = trig_internal::ReduceAndKernels(x);
  switch (static_cast<std::int64_t>(k.n) & 3) {
    case 0: return {k.sin_r, k.cos_r};
    case 1: return {k.cos_r, -k.sin_r};
    case 2: return {-k.sin_r, -k.cos_r};
    default: return {-k.cos_r, k.sin_r};
  }
}

/// FastSinCos of two or four angles at once (V = Double2, Double4), lane by lane: the same
/// operations on each lane, so the same bits as one call per lane (tests/engine/trig_test.cc
/// checks them bit for bit), in about the time of one.
template <typename V>
[[gnu::always_inline]] inline void FastSinCosLanes(V x, V& sin, V& cos) {
  using I = typename Lanes<V>::Int;
  if (!AllLanesAbsAtMost(x, kFastSinCosMaxRad)) {
    for (int i = 0; i < Lanes<V>::kCount; ++i) {
      const SinCos s = FastSinCos(x[i]);
      sin[i] = s.sin, cos[i] = s.cos;
    }
    return;
  }
  const trig_internal::Reduced<V> k = trig_internal::ReduceAndKernels(x);
  // The quadrant n & 3 as FastSinCos's switch uses it: odd swaps sin and cos; sin is negated in
  // quadrants 2 and 3, cos in 1 and 2 (a sign-bit flip is exactly unary minus).
  const I q = std::bit_cast<I>(k.t) & 3;
  const I swap = -(q & 1);
  sin = std::bit_cast<V>(std::bit_cast<I>(Select(swap, k.cos_r, k.sin_r)) ^ ((q & 2) << 62));
  cos = std::bit_cast<V>(std::bit_cast<I>(Select(swap, k.sin_r, k.cos_r)) ^ (((q + 1) & 2) << 62));
}

/// FastSinCosLanes of two angles.
[[gnu::always_inline]] inline void FastSinCos2(Double2 x, Double2& sin, Double2& cos) { FastSinCosLanes(x, sin, cos); }

/// sin and cos of (a + d) from those of a: the angle-addition formulas, with sin d and
/// cos d − 1 from their Taylor series. RK4's inner stages move each Euler angle by h·rate, a few
/// milliradians, so this replaces a libm sincos (about 10 ns) by a dozen multiplies that overlap.
/// For |d| ≤ kMaxSmallAngleRad the series' truncation error is below d⁹/9! ≈ 5e-18, far under
/// the rounding of the result (an ulp of 1 is 2.2e-16; tests/engine/trig_test.cc measures the
/// whole against long double). A larger or non-finite d falls back to libm on a + d.
inline constexpr double kMaxSmallAngleRad = 0.05;
/// Up to here (2⁻⁹ rad: a rate of 3.9 rad/s over half a 1 ms step) shorter series suffice.
inline constexpr double kShortSeriesMaxRad = 0.001953125;
inline SinCos SinCosOfSum(const SinCos& a, double a_rad, double d) {
  SinCos s;
  if (std::abs(d) <= kShortSeriesMaxRad) {
    trig_internal::ShortSeriesSum(a.sin, a.cos, d, s.sin, s.cos);
  } else if (std::abs(d) <= kMaxSmallAngleRad) {
    // Estrin's scheme in d²: short dependency chains.
    const double d2 = d * d, d4 = d2 * d2;
    const double sin_d = d + (d * d2) * ((-1.0 / 6 + d2 * (1.0 / 120)) + d4 * (-1.0 / 5040));
    const double cos_d_minus_1 = d2 * ((-0.5 + d2 * (1.0 / 24)) + d4 * (-1.0 / 720 + d2 * (1.0 / 40320)));
    trig_internal::AddAngle(a.sin, a.cos, sin_d, cos_d_minus_1, s.sin, s.cos);
  } else {
    s = SinCosOf(a_rad + d);  // also NaN
  }
  return s;
}

/// SinCosOfSum of two or four angles at once (V = Double2, Double4), lane by lane, the same
/// bits as one call per lane. Every increment within kShortSeriesMaxRad (the usual case) takes
/// the short series in the lanes; otherwise each lane goes through SinCosOfSum.
template <typename V>
[[gnu::always_inline]] inline void SinCosOfSumLanes(V a_sin, V a_cos, V a_rad, V d, V& sin, V& cos) {
  if (!AllLanesAbsAtMost(d, kShortSeriesMaxRad)) {
    for (int i = 0; i < Lanes<V>::kCount; ++i) {
      const SinCos s = SinCosOfSum({a_sin[i], a_cos[i]}, a_rad[i], d[i]);
      sin[i] = s.sin, cos[i] = s.cos;
    }
    return;
  }
  trig_internal::ShortSeriesSum(a_sin, a_cos, d, sin, cos);
}

/// SinCosOfSumLanes of two angles.
[[gnu::always_inline]] inline void SinCosOfSum2(Double2 a_sin, Double2 a_cos, Double2 a_rad, Double2 d, Double2& sin,
                                                Double2& cos) {
  SinCosOfSumLanes(a_sin, a_cos, a_rad, d, sin, cos);
}

/// Largest error of ApproxAtan2, in radians (tests/engine/trig_test.cc measures it).
inline constexpr double kApproxAtan2MaxErrorRad = 4e-6;

/// atan2(y, x) within kApproxAtan2MaxErrorRad, for finite (x, y) ≠ (0, 0), with atan2's signs
/// (−π for y = −0 and x < 0): octant reduction, then a degree-11 odd polynomial for atan on
/// [0, 1] (least squares, weighted for absolute error in the angle). For decisions with that
/// much margin, never for a result: the LIDAR chooses the beams worth an exact ray–circle test
/// with it, with eight libm calls fewer per object and scan.
inline double ApproxAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const bool steep = ay > ax;
  const double t = steep ? ax / ay : ay / ax, u = t * t;  // t ∈ [0, 1]
  double a = t * (0.999966862877621 +
                  u * (-0.332481648738248 +
                       u * (0.19294165345748004 +
                            u * (-0.11535365329130351 + u * (0.051801788019971005 + u * -0.011480187496254353)))));
  if (steep) a = std::numbers::pi / 2 - a;
  if (x < 0.0) a = std::numbers::pi - a;
  return std::signbit(y) ? -a : a;
}

}  // namespace saa::engine
