#include "avoiders/field.h"

#include <cmath>

#include <gtest/gtest.h>


namespace saa::avoiders {
namespace {

engine::Track Object(Eigen::Vector2d p, Eigen::Vector2d v, double radius) {
  engine::Track t;
  t.position_m = p;
  t.velocity_mps = v;
  t.radius_m = radius;
  t.confirmed = true;
  return t;
}

AvoiderOutput Command(const FieldConfig& c, const engine::Track& t, Eigen::Vector2d pilot = {0, 0}) {
  FieldAvoider f(c);
  AvoiderInput in;
  in.pilot_velocity_mps = pilot;
  in.r_max_mps = 100.0;  // no clipping: see the raw field
  in.tracks = std::span<const engine::Track>(&t, 1);
  return f.Command(in);
}

TEST(Field, RepulsionPointsAwayFromTheObjectAndFallsWithDistance) {
  FieldConfig c;
  c.tangential_ratio = 0.0;
  c.closing_gain = 0.0;
  // Object to the north-east of a UAV at rest: the push points south-west.
  const Eigen::Vector2d dir = Eigen::Vector2d(1, 1).normalized();
  double previous = std::numeric_limits<double>::infinity();
  for (double d : {1.5, 2.0, 3.0, 5.0, 7.0}) {
    const Eigen::Vector2d v = Command(c, Object(d * dir, {0, 0}, 0.5)).velocity_mps;
    EXPECT_NEAR(v.normalized().dot(-dir), 1.0, 1e-12) << d;
    EXPECT_LT(v.norm(), previous) << d;  // strictly weaker farther away
    previous = v.norm();
    // Khatib: η (1/ρ − 1/ρ₀) / ρ² with ρ the distance to the periphery.
    const double rho = d - 0.5;
    EXPECT_NEAR(v.norm(), c.gain * (1 / rho - 1 / c.influence_m) / (rho * rho), 1e-12);
  }
  EXPECT_EQ(Command(c, Object(9.0 * dir, {0, 0}, 0.5)).velocity_mps, Eigen::Vector2d::Zero());  // beyond ρ₀
}

TEST(Field, ClosingObjectsPushHarderAndTheResultIsClipped) {
  FieldConfig c;
  c.tangential_ratio = 0.0;
  const double still = Command(c, Object({5, 0}, {0, 0}, 0.5)).velocity_mps.norm();
  const double closing = Command(c, Object({5, 0}, {-2, 0}, 0.5)).velocity_mps.norm();
  const double receding = Command(c, Object({5, 0}, {2, 0}, 0.5)).velocity_mps.norm();
  EXPECT_GT(closing, still);
  EXPECT_DOUBLE_EQ(receding, still);  // only closing speed counts
  FieldAvoider f(c);
  const engine::Track t = Object({2, 0}, {-3, 0}, 0.5);
  AvoiderInput in;
  in.pilot_velocity_mps = {1.5, 0};
  in.r_max_mps = 1.5;
  in.tracks = std::span<const engine::Track>(&t, 1);
  EXPECT_NEAR(f.Command(in).velocity_mps.norm(), 1.5, 1e-12);
}

TEST(Field, TangentialPushWidensTheMissAndBreaksTheHeadOnTie) {
  const FieldConfig c;
  // Exact head-on, object due north: pushed back and to the right (east, +y).
  EXPECT_GT(Command(c, Object({5, 0}, {-1, 0}, 0.5)).velocity_mps.y(), 0.0);
  // Passing with the object slightly east: pushed further west.
  EXPECT_LT(Command(c, Object({5, 0.5}, {-1, 0}, 0.5)).velocity_mps.y(), 0.0);
  EXPECT_GT(Command(c, Object({5, -0.5}, {-1, 0}, 0.5)).velocity_mps.y(), 0.0);
}

// Head-on resolution: scenarios_test.cc, with the other avoiders.

}  // namespace
}  // namespace saa::avoiders
