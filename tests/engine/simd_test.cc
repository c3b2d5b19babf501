// engine/simd.h's helpers against the scalar operations they stand for.

#include "engine/simd.h"

#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "engine/vehicle.h"

namespace saa::engine {
namespace {

TEST(Simd, AllFiniteAgreesWithEigenForEveryNonFiniteValueInEverySlot) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double kNan = std::numeric_limits<double>::quiet_NaN();
  StateVector x;
  for (int i = 0; i < 12; ++i) x[i] = 0.5 * i - 2.0;
  EXPECT_TRUE(AllFinite(x));
  for (int i = 0; i < 12; ++i) {
    for (double bad : {kInf, -kInf, kNan, -kNan}) {
      StateVector y = x;
      y[i] = bad;
      EXPECT_EQ(AllFinite(y), y.allFinite()) << "slot " << i << ": " << bad;
      EXPECT_FALSE(AllFinite(y)) << "slot " << i << ": " << bad;
    }
  }
  // Finite extremes: the largest, the smallest subnormal, negative zero.
  for (double edge : {std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
                      std::numeric_limits<double>::denorm_min(), -0.0}) {
    StateVector y = x;
    y[5] = edge;
    EXPECT_TRUE(AllFinite(y)) << edge;
  }
  StateVector all_max = StateVector::Constant(std::numeric_limits<double>::max());
  EXPECT_TRUE(AllFinite(all_max));
}

TEST(Simd, SqrtAndSelectWorkLaneByLane) {
  const Double2 v = {2.0, 1e-300};
  const Double2 r = Sqrt(v);
  EXPECT_EQ(r[0], std::sqrt(2.0));
  EXPECT_EQ(r[1], std::sqrt(1e-300));
  EXPECT_TRUE(std::isnan(Sqrt(Double2{-1.0, 4.0})[0]));
  EXPECT_EQ(Sqrt(Double2{-1.0, 4.0})[1], 2.0);
  const Int2 first = {-1, 0};
  const Double2 s = Select(first, Double2{1.0, 2.0}, Double2{3.0, 4.0});
  EXPECT_EQ(s[0], 1.0);
  EXPECT_EQ(s[1], 4.0);
}

TEST(Simd, AllLanesAbsAtMostIsTheScalarTestOfEveryLane) {
  // Each special value in each lane of two and of four, next to ordinary lanes: the vector test
  // must agree with |x| <= limit lane by lane (false for NaN), at the limit and one ulp beyond.
  constexpr double kLimit = 0.001953125, kInf = std::numeric_limits<double>::infinity();
  const double kNan = std::numeric_limits<double>::quiet_NaN();
  const double values[] = {0.0, -0.0, 1e-300, kLimit, -kLimit, std::nextafter(kLimit, 1.0), -std::nextafter(kLimit, 1.0),
                           1.0, kInf, -kInf,  kNan,   -kNan};
  const auto scalar = [&](const double* v, int n) {
    bool all = true;
    for (int i = 0; i < n; ++i) all = all && std::abs(v[i]) <= kLimit;
    return all;
  };
  for (double special : values) {
    for (int lane = 0; lane < 4; ++lane) {
      Double4 four = {1e-4, -2e-4, 3e-4, -4e-4};
      four[lane] = special;
      const double f[4] = {four[0], four[1], four[2], four[3]};
      EXPECT_EQ(AllLanesAbsAtMost(four, kLimit), scalar(f, 4)) << "lane " << lane << " of 4: " << special;
      if (lane < 2) {
        Double2 two = {1e-4, -2e-4};
        two[lane] = special;
        const double t[2] = {two[0], two[1]};
        EXPECT_EQ(AllLanesAbsAtMost(two, kLimit), scalar(t, 2)) << "lane " << lane << " of 2: " << special;
      }
    }
  }
  EXPECT_TRUE(AllLanesAbsAtMost(Double4{kLimit, -kLimit, 0.0, -0.0}, kLimit));
  EXPECT_FALSE(AllLanesAbsAtMost(Double2{0.0, kNan}, kLimit));
}

}  // namespace
}  // namespace saa::engine
