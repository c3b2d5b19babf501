#include "engine/world.h"

#include <cmath>

#include <gtest/gtest.h>

namespace saa::engine {
namespace {

// Integrates p' = v(t) with v from ObjectAt itself (RK4, fine step): checks that the closed-form
// position is the integral of the closed-form velocity, for turns, speed changes and stops.
Eigen::Vector2d Integrated(const ObjectConfig& o, double t_end) {
  Eigen::Vector2d p = o.position_m;
  const int n = 20000;
  const double h = t_end / n;
  for (int i = 0; i < n; ++i) {
    const double t = i * h;
    p += h / 6.0 *
         (ObjectAt(o, t).velocity_mps + 4.0 * ObjectAt(o, t + h / 2).velocity_mps + ObjectAt(o, t + h).velocity_mps);
  }
  return p;
}

TEST(World, ConstantVelocityIsExact) {
  const ObjectConfig o{{30, -10}, {-3, 1}, 1.0};
  EXPECT_EQ(ObjectAt(o, 7.5).center_m, Eigen::Vector2d(30 - 22.5, -10 + 7.5));
  EXPECT_EQ(ObjectAt(o, 7.5).velocity_mps, o.velocity_mps);
}

TEST(World, ManoeuvringObjectIsTheIntegralOfItsVelocity) {
  for (const ObjectConfig& o : {ObjectConfig{{0, 0}, {2, 0}, 1, 20.0, 0.0}, ObjectConfig{{5, 5}, {0, 3}, 1, -15.0, 0.4},
                                ObjectConfig{{1, 2}, {1, 1}, 1, 0.0, 0.5}, ObjectConfig{{0, 0}, {3, 0}, 1, 10.0, -0.5},
                                ObjectConfig{{0, 0}, {2, 0}, 1, 1e-7, 0.1}}) {
    for (double t : {0.5, 4.0, 12.0}) {
      EXPECT_LT((ObjectAt(o, t).center_m - Integrated(o, t)).norm(), 1e-6) << o.turn_rate_deg_s << " " << t;
    }
  }
}

TEST(World, TurnAndStopAnalytics) {
  // A 2 m/s object turning right at 18°/s is back where it started after 20 s (a full circle).
  const ObjectConfig circle{{3, 4}, {2, 0}, 1, 18.0, 0.0};
  EXPECT_LT((ObjectAt(circle, 20.0).center_m - circle.position_m).norm(), 1e-9);
  EXPECT_NEAR(ObjectAt(circle, 5.0).velocity_mps.x(), 0.0, 1e-12);  // a quarter turn: now east
  EXPECT_NEAR(ObjectAt(circle, 5.0).velocity_mps.y(), 2.0, 1e-12);
  // Decelerating at 0.5 m/s² from 3 m/s stops after 6 s, 9 m down the track, and stays.
  const ObjectConfig braking{{0, 0}, {3, 0}, 1, 0.0, -0.5};
  EXPECT_NEAR(ObjectAt(braking, 6.0).center_m.x(), 9.0, 1e-12);
  EXPECT_NEAR(ObjectAt(braking, 20.0).center_m.x(), 9.0, 1e-12);
  EXPECT_EQ(ObjectAt(braking, 20.0).velocity_mps, Eigen::Vector2d::Zero());
}

}  // namespace
}  // namespace saa::engine
