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

}  // namespace
}  // namespace saa::engine
