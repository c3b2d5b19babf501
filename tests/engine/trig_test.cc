// The fast trigonometry of engine/trig.h against long double (x87, 64-bit significand: about
// 2 000 times finer than double), over each routine's whole input range; its two-lane forms
// against the scalar ones, bit for bit; and WrapAngle's fast paths against the remainder() they
// skip.

#include "engine/trig.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "engine/angles.h"

namespace saa::engine {
namespace {

constexpr double kUlpOfOne = std::numeric_limits<double>::epsilon();  // 2.2e-16

struct Worst {
  double error = 0.0;
  double at = 0.0;
  void Add(double e, double x) {
    if (e > error) error = e, at = x;
  }
};

// Absolute errors of FastSinCos(x) against long double; the values lie in [−1, 1], where one
// ulp is at most 2.2e-16.
void Measure(double x, Worst& sin_err, Worst& cos_err) {
  const SinCos f = FastSinCos(x);
  const long double xl = x;
  sin_err.Add(static_cast<double>(std::fabs(static_cast<long double>(f.sin) - std::sin(xl))), x);
  cos_err.Add(static_cast<double>(std::fabs(static_cast<long double>(f.cos) - std::cos(xl))), x);
}

TEST(Trig, FastSinCosIsWithinAnUlpOfTheExactValuesOverItsWholeRange) {
  std::mt19937_64 rng(7);
  Worst sin_err, cos_err;
  // The angles a simulation meets: uniform over a few turns.
  std::uniform_real_distribution<double> turns(-20.0, 20.0);
  for (int i = 0; i < 400000; ++i) Measure(turns(rng), sin_err, cos_err);
  // Every magnitude up to the hand-over to libm, log-uniform, both signs.
  std::uniform_real_distribution<double> exponent(-30.0, 19.0);
  for (int i = 0; i < 400000; ++i) {
    const double x = std::exp2(exponent(rng));
    Measure(i % 2 ? x : -x, sin_err, cos_err);
  }
  // Near multiples of π/2 (where the reduction cancels) and at the quadrant boundaries ±π/4.
  for (int k = -100000; k <= 100000; k += 7) {
    const double m = k * (std::numbers::pi / 2);
    for (double d : {0.0, 1e-12, -1e-12, 1e-6, std::numbers::pi / 4, -std::numbers::pi / 4}) Measure(m + d, sin_err, cos_err);
    Measure(std::nextafter(m, 0.0), sin_err, cos_err);
  }
  Measure(kFastSinCosMaxRad, sin_err, cos_err);
  Measure(-kFastSinCosMaxRad, sin_err, cos_err);
  EXPECT_LE(sin_err.error, kUlpOfOne) << "at x = " << sin_err.at;
  EXPECT_LE(cos_err.error, kUlpOfOne) << "at x = " << cos_err.at;
}

TEST(Trig, FastSinCosHandsLargeAndNonFiniteArgumentsToLibm) {
  for (double x : {std::nextafter(kFastSinCosMaxRad, 1e300), 1e6, -3e9, 1e300}) {
    EXPECT_EQ(FastSinCos(x).sin, std::sin(x)) << x;
    EXPECT_EQ(FastSinCos(x).cos, std::cos(x)) << x;
  }
  for (double x : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()}) {
    EXPECT_TRUE(std::isnan(FastSinCos(x).sin)) << x;
    EXPECT_TRUE(std::isnan(FastSinCos(x).cos)) << x;
  }
}

TEST(Trig, SinCosOfSumAgreesWithTheExactSumToRoundingOverBothSeriesAndTheFallback) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-1000.0, 1000.0), unit(-1.0, 1.0);
  Worst sin_err, cos_err;
  for (int i = 0; i < 600000; ++i) {
    const double a = angle(rng);
    // d over each regime: the short series, the long one, and beyond (libm on a + d).
    const double limit = i % 3 == 0 ? kShortSeriesMaxRad : i % 3 == 1 ? kMaxSmallAngleRad : 1.0;
    const double d = limit * unit(rng);
    const SinCos s = SinCosOfSum(SinCosOf(a), a, d);
    // sin(a + d) = sin a cos d + cos a sin d, in long double: exact to ~1e-19 for any a.
    const long double al = a, dl = d;
    const long double sin_ref = std::sin(al) * std::cos(dl) + std::cos(al) * std::sin(dl);
    const long double cos_ref = std::cos(al) * std::cos(dl) - std::sin(al) * std::sin(dl);
    sin_err.Add(static_cast<double>(std::fabs(static_cast<long double>(s.sin) - sin_ref)), d);
    cos_err.Add(static_cast<double>(std::fabs(static_cast<long double>(s.cos) - cos_ref)), d);
  }
  // libm's sin a and cos a carry up to half an ulp each, and the fallback rounds a + d (an ulp
  // of 1000 is 1.1e-13: the ±1-range fallback is measured on a within ±1000, so allow that).
  EXPECT_LE(sin_err.error, 1.2e-13) << "at d = " << sin_err.at;
  EXPECT_LE(cos_err.error, 1.2e-13) << "at d = " << cos_err.at;
}

TEST(Trig, SinCosOfSumWithinTheSeriesRangeIsAsAccurateAsLibm) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> angle(-50.0, 50.0), unit(-1.0, 1.0);
  Worst sin_err, cos_err;
  for (int i = 0; i < 600000; ++i) {
    const double a = angle(rng), d = (i % 2 ? kShortSeriesMaxRad : kMaxSmallAngleRad) * unit(rng);
    const SinCos s = SinCosOfSum(SinCosOf(a), a, d);
    const long double al = a, dl = d;
    sin_err.Add(static_cast<double>(std::fabs(static_cast<long double>(s.sin) -
                                              (std::sin(al) * std::cos(dl) + std::cos(al) * std::sin(dl)))), d);
    cos_err.Add(static_cast<double>(std::fabs(static_cast<long double>(s.cos) -
                                              (std::cos(al) * std::cos(dl) - std::sin(al) * std::sin(dl)))), d);
  }
  // Two roundings on top of libm's inputs: within 1.5 ulp of one.
  EXPECT_LE(sin_err.error, 1.5 * kUlpOfOne) << "at d = " << sin_err.at;
  EXPECT_LE(cos_err.error, 1.5 * kUlpOfOne) << "at d = " << cos_err.at;
}

TEST(Trig, SinCosOfSumPropagatesNonFiniteIncrements) {
  const SinCos a = SinCosOf(0.3);
  EXPECT_TRUE(std::isnan(SinCosOfSum(a, 0.3, std::numeric_limits<double>::quiet_NaN()).sin));
  EXPECT_TRUE(std::isnan(SinCosOfSum(a, 0.3, std::numeric_limits<double>::infinity()).cos));
}

// The two-lane forms promise the bits of two scalar calls, NaN and libm hand-over included.
bool SameBits(const SinCos& a, const SinCos& b) {
  return std::bit_cast<std::uint64_t>(a.sin) == std::bit_cast<std::uint64_t>(b.sin) &&
         std::bit_cast<std::uint64_t>(a.cos) == std::bit_cast<std::uint64_t>(b.cos);
}

TEST(Trig, FastSinCos2GivesTheBitsOfTwoFastSinCosCallsInEveryQuadrant) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> turns(-20.0, 20.0), exponent(-30.0, 19.0);
  const auto check = [](double x0, double x1) {
    Double2 sin, cos;
    FastSinCos2(Double2{x0, x1}, sin, cos);
    ASSERT_TRUE(SameBits({sin[0], cos[0]}, FastSinCos(x0))) << x0 << " (with " << x1 << ")";
    ASSERT_TRUE(SameBits({sin[1], cos[1]}, FastSinCos(x1))) << x1 << " (with " << x0 << ")";
  };
  for (int i = 0; i < 200000; ++i) check(turns(rng), turns(rng));
  for (int i = 0; i < 200000; ++i) {
    const double a = std::exp2(exponent(rng)), b = std::exp2(exponent(rng));
    check(i % 2 ? a : -a, i % 3 ? -b : b);
  }
  // Each lane in each quadrant, next to the other lane in each quadrant, at the boundaries.
  for (int k0 = -8; k0 <= 8; ++k0) {
    for (int k1 = -8; k1 <= 8; ++k1) {
      const double m0 = k0 * (std::numbers::pi / 4), m1 = k1 * (std::numbers::pi / 4);
      check(m0, m1);
      check(std::nextafter(m0, 1e9), std::nextafter(m1, -1e9));
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (double big : {std::nextafter(kFastSinCosMaxRad, 1e300), -3e9, nan, inf, -inf, -0.0}) {
    check(big, 0.3);
    check(-1.2, big);
  }
}

TEST(Trig, SinCosOfSum2GivesTheBitsOfTwoSinCosOfSumCallsInEverySeriesRegime) {
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> angle(-50.0, 50.0), unit(-1.0, 1.0);
  const double limits[] = {kShortSeriesMaxRad, kMaxSmallAngleRad, 1.0};
  for (int i = 0; i < 300000; ++i) {
    const double a0 = angle(rng), a1 = angle(rng);
    // Both short (the two-lane path), or either lane in another regime (the scalar hand-over).
    const double d0 = limits[i % 3] * unit(rng), d1 = limits[(i / 3) % 3] * unit(rng);
    const SinCos b0 = SinCosOf(a0), b1 = SinCosOf(a1);
    Double2 sin, cos;
    SinCosOfSum2(Double2{b0.sin, b1.sin}, Double2{b0.cos, b1.cos}, Double2{a0, a1}, Double2{d0, d1}, sin, cos);
    ASSERT_TRUE(SameBits({sin[0], cos[0]}, SinCosOfSum(b0, a0, d0))) << a0 << " + " << d0;
    ASSERT_TRUE(SameBits({sin[1], cos[1]}, SinCosOfSum(b1, a1, d1))) << a1 << " + " << d1;
  }
  const SinCos b = SinCosOf(0.7);
  for (double d : {kShortSeriesMaxRad, -kShortSeriesMaxRad, std::nextafter(kShortSeriesMaxRad, 1.0), 0.0, -0.0,
                   std::numeric_limits<double>::quiet_NaN()}) {
    Double2 sin, cos;
    SinCosOfSum2(Double2{b.sin, b.sin}, Double2{b.cos, b.cos}, Double2{0.7, 0.7}, Double2{d, 1e-4}, sin, cos);
    EXPECT_TRUE(SameBits({sin[0], cos[0]}, SinCosOfSum(b, 0.7, d))) << d;
    EXPECT_TRUE(SameBits({sin[1], cos[1]}, SinCosOfSum(b, 0.7, 1e-4))) << d;
  }
}

TEST(Trig, FourLanesGiveTheBitsOfOneCallPerLaneInEveryQuadrantAndSeriesRegime) {
  // Dynamics::Step's form: roll, pitch, yaw and a zero lane. Each lane in each quadrant and each
  // series regime, next to lanes in the others, and each out-of-range value in each lane.
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> turns(-20.0, 20.0), unit(-1.0, 1.0);
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const double special[] = {std::nextafter(kFastSinCosMaxRad, 1e300), -3e9, nan, inf, -inf, -0.0, 0.0};
  const double limits[] = {kShortSeriesMaxRad, kMaxSmallAngleRad, 1.0};
  for (int i = 0; i < 200000; ++i) {
    Double4 x;
    for (int l = 0; l < 4; ++l) x[l] = (i + l) % 5 == 0 ? (i / 5 % 17 - 8) * (std::numbers::pi / 4) : turns(rng);
    if (i % 97 == 0) x[i / 97 % 4] = special[i / 388 % std::size(special)];
    Double4 sin, cos;
    FastSinCosLanes(x, sin, cos);
    for (int l = 0; l < 4; ++l) ASSERT_TRUE(SameBits({sin[l], cos[l]}, FastSinCos(x[l]))) << "lane " << l << ": " << x[l];

    Double4 d, a_sin, a_cos;
    for (int l = 0; l < 4; ++l) {
      d[l] = (i % 4 == 0 ? limits[(i / 4 + l) % 3] : kShortSeriesMaxRad) * unit(rng);
      const SinCos b = SinCosOf(x[l]);
      a_sin[l] = b.sin, a_cos[l] = b.cos;
    }
    if (i % 89 == 0) d[i / 89 % 4] = i / 356 % 2 ? nan : std::nextafter(kShortSeriesMaxRad, 1.0);
    SinCosOfSumLanes(a_sin, a_cos, x, d, sin, cos);
    for (int l = 0; l < 4; ++l) {
      ASSERT_TRUE(SameBits({sin[l], cos[l]}, SinCosOfSum({a_sin[l], a_cos[l]}, x[l], d[l])))
          << "lane " << l << ": " << x[l] << " + " << d[l];
    }
  }
}

TEST(Trig, ApproxAtan2IsWithinItsBoundOfAtan2OverTheWholePlane) {
  // Every direction, at magnitudes from the subnormal to the huge, against libm's atan2 (within
  // an ulp, far finer than the bound). The error is measured on the circle, so π and −π agree.
  Worst worst;
  const auto check = [&](double y, double x) {
    const double e = std::abs(WrapAngle(ApproxAtan2(y, x) - std::atan2(y, x)));
    worst.Add(e, std::atan2(y, x));
  };
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi), log_scale(-300.0, 300.0);
  for (int i = 0; i < 400000; ++i) {
    const double a = angle(rng), r = std::pow(10.0, log_scale(rng));
    check(r * std::sin(a), r * std::cos(a));
  }
  for (int i = 0; i <= 100000; ++i) check(i / 100000.0, 1.0), check(1.0, i / 100000.0);  // each octant's whole range
  EXPECT_LE(worst.error, kApproxAtan2MaxErrorRad) << "at " << worst.at;
  EXPECT_GT(worst.error, kApproxAtan2MaxErrorRad / 4) << "the bound is far from the measured error";
  // The axes and the diagonals, signed zeros included, to atan2's values and signs.
  for (double y : {0.0, -0.0, 1.0, -1.0, 1e-310}) {
    for (double x : {0.0, -0.0, 1.0, -1.0, 1e-310}) {
      if (x == 0.0 && y == 0.0) continue;  // outside the domain
      const double approx = ApproxAtan2(y, x), exact = std::atan2(y, x);
      EXPECT_NEAR(approx, exact, kApproxAtan2MaxErrorRad) << y << ", " << x;
      EXPECT_EQ(std::signbit(approx), std::signbit(exact)) << y << ", " << x;
    }
  }
}

TEST(Angles, WrapAngleFastPathIsBitIdenticalToRemainder) {
  const auto reference = [](double x) {
    double a = std::remainder(x, 2.0 * std::numbers::pi);
    if (a <= -std::numbers::pi) a += 2.0 * std::numbers::pi;
    return a;
  };
  // Bit for bit, the sign of a zero included: both fast paths (|x| ≤ π, and π < |x| ≤ 9) and
  // the libm call beyond them.
  const auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> in(-12.0, 12.0);
  for (int i = 0; i < 400000; ++i) {
    const double x = in(rng);
    ASSERT_EQ(bits(WrapAngle(x)), bits(reference(x))) << x;
  }
  const double two_pi = 2.0 * std::numbers::pi, three_pi = 3.0 * std::numbers::pi;
  for (double x : {std::numbers::pi, -std::numbers::pi, std::nextafter(std::numbers::pi, 4.0),
                   std::nextafter(-std::numbers::pi, -4.0), std::nextafter(std::numbers::pi, 0.0), 0.0, -0.0, 7.0, -1e9,
                   two_pi, -two_pi, std::nextafter(two_pi, 0.0), std::nextafter(-two_pi, 0.0), 9.0, -9.0,
                   std::nextafter(9.0, 10.0), std::nextafter(-9.0, -10.0), three_pi, -three_pi}) {
    EXPECT_EQ(bits(WrapAngle(x)), bits(reference(x))) << x;
  }
}

}  // namespace
}  // namespace saa::engine
