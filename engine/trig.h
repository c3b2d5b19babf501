#pragma once

// Trigonometry on the simulation's per-step path. libm's sincos costs about 10 ns here and the
// integrator needs the attitude's sines and cosines at four RK4 stages of every 1 ms step; these
// routines give the same values to within rounding (tests/engine/trig_test.cc measures them
// against long double over their whole input range) at a fraction of the cost.

#include <cmath>
#include <cstdint>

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

/// sin and cos of x, within about one ulp of the exact values (and of libm), for any finite x.
/// Cody–Waite reduction by π/2 in three 33-bit parts, then the minimax kernels of fdlibm
/// (Sun Microsystems, 1993: k_sin.c, k_cos.c, whose coefficients these are) on [−π/4, π/4].
/// Inline and branch-light, so the three Euler angles of a step overlap: 7.2 ns against libm's
/// 10.5 in bench/trig_bench.cc on the development VM, and less inside the step.
[[gnu::always_inline]] inline SinCos FastSinCos(double x) {
  if (!(std::abs(x) <= kFastSinCosMaxRad)) return SinCosOf(x);  // also NaN and ±∞
  constexpr double kTwoOverPi = 6.36619772367581382433e-01;
  constexpr double kPio2_1 = 1.57079632673412561417e+00;  // first 33 bits of π/2
  constexpr double kPio2_2 = 6.07710050630396597660e-11;  // next 33 bits
  constexpr double kPio2_3 = 2.02226624871116645580e-21;  // next 33 bits
  constexpr double kRound = 6755399441055744.0;           // 1.5 · 2⁵²: adding it rounds to an integer
  const double n = (x * kTwoOverPi + kRound) - kRound;    // nearest integer, ties to even
  const double r = ((x - n * kPio2_1) - n * kPio2_2) - n * kPio2_3;  // x − n π/2, |r| ≤ π/4 (+ε)
  const double z = r * r;
  // fdlibm __kernel_sin (y = 0) and __kernel_cos (y = 0).
  constexpr double S1 = -1.66666666666666324348e-01, S2 = 8.33333333332248946124e-03,
                   S3 = -1.98412698298579493134e-04, S4 = 2.75573137070700676789e-06,
                   S5 = -2.50507602534068634195e-08, S6 = 1.58969099521155010221e-10;
  constexpr double C1 = 4.16666666666666019037e-02, C2 = -1.38888888888741095749e-03,
                   C3 = 2.48015872894767294178e-05, C4 = -2.75573143513906633035e-07,
                   C5 = 2.08757232129817482790e-09, C6 = -1.13596475577881948265e-11;
  const double z2 = z * z;
  const double ps = S2 + z * S3 + z2 * (S4 + z * S5 + z2 * S6);
  const double sin_r = r + (z * r) * (S1 + z * ps);
  const double pc = z * ((C1 + z * C2) + z2 * ((C3 + z * C4) + z2 * (C5 + z * C6)));
  const double hz = 0.5 * z, w = 1.0 - hz;
  const double cos_r = w + (((1.0 - w) - hz) + z * pc);
  switch (static_cast<std::int64_t>(n) & 3) {
    case 0: return {sin_r, cos_r};
    case 1: return {cos_r, -sin_r};
    case 2: return {-sin_r, -cos_r};
    default: return {-cos_r, sin_r};
  }
}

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
  const double d2 = d * d;
  double sin_d, cos_d_minus_1;
  if (std::abs(d) <= kShortSeriesMaxRad) {
    // Truncation below d⁷/7! and d⁶/6! < 1e-19: what an RK4 stage at ordinary body rates needs.
    sin_d = d + (d * d2) * (-1.0 / 6 + d2 * (1.0 / 120));
    cos_d_minus_1 = d2 * (-0.5 + d2 * (1.0 / 24));
  } else if (std::abs(d) <= kMaxSmallAngleRad) {
    // Estrin's scheme in d²: short dependency chains.
    const double d4 = d2 * d2;
    sin_d = d + (d * d2) * ((-1.0 / 6 + d2 * (1.0 / 120)) + d4 * (-1.0 / 5040));
    cos_d_minus_1 = d2 * ((-0.5 + d2 * (1.0 / 24)) + d4 * (-1.0 / 720 + d2 * (1.0 / 40320)));
  } else {
    return SinCosOf(a_rad + d);  // also NaN
  }
  return {a.sin + (a.sin * cos_d_minus_1 + a.cos * sin_d), a.cos + (a.cos * cos_d_minus_1 - a.sin * sin_d)};
}

}  // namespace saa::engine
