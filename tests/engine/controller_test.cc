#include "engine/controller.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>

#include "engine/angles.h"
#include "engine/mixer.h"

namespace saa::engine {
namespace {

using namespace state;

StateVector Level(double yaw = 0.0) {
  StateVector x = StateVector::Zero();
  x[kZ] = -2.0;
  x[kYaw] = yaw;
  return x;
}

TEST(AttitudeControl, RollStepFollowsTheDoublePoleAtMinus40) {
  // φ̈ = K φ̇ + (L w / I_x)(φ_d − φ) with K = −80, L w / I_x = 1600: φ(t) = φ_d (1 − (1 + 40 t) e^{−40 t}).
  // Pure roll keeps the pitch rate zero, so the neglected gyroscopic term stays zero too.
  const VehicleParams p;
  const ControlConfig c;
  const double roll_d = DegToRad(2.0), dt = 1e-4;
  StateVector x = Level();
  double max_err = 0.0;
  for (int k = 1; k <= 2000; ++k) {
    const Allocation a = Allocate(p, AttitudeControl(c, p, x, {roll_d, 0.0, 0.0, p.mass_kg * p.gravity_mps2}));
    ASSERT_FALSE(a.roll_pitch_reduced || a.thrust_clipped || a.yaw_reduced);
    x = Rk4Step(p, x, a.rotor_speeds_radps, dt);
    const double t = k * dt;
    max_err = std::max(max_err, std::abs(x[kRoll] - roll_d * (1 - (1 + 40 * t) * std::exp(-40 * t))));
  }
  EXPECT_LT(max_err, 1e-3 * roll_d);  // the input is held over each 0.1 ms step
}

TEST(AttitudeControl, YawErrorIsWrappedTheShortWay) {
  const VehicleParams p;
  const ControlConfig c;
  // At 170° wanting −170°: the short way is +20°, so the yaw torque demand is positive.
  const Inputs u = AttitudeControl(c, p, Level(DegToRad(170)), {0, 0, DegToRad(-170), 6.0});
  EXPECT_NEAR(u[3], c.w_yaw * DegToRad(20), 1e-12);
}

TEST(VelocityController, Eq16ThrustIsMassTimesGMinusVerticalCommand) {
  const VehicleParams p;
  ControlConfig c;
  VelocityController v(c, p);
  StateVector x = Level();
  x[kZ] = -1.95;  // 5 cm low
  const AttitudeSetpoint sp = v.Update(x, {{0, 0}, -2.0});
  EXPECT_NEAR(sp.thrust_n, p.mass_kg * (p.gravity_mps2 - c.k_z * (-2.0 + 1.95)), 1e-12);
}

TEST(VelocityController, TiltSolvesEq17ForEveryHeading) {
  // Small command: the tilt must reproduce ũ under Eq. 15 for the yaw it was solved for.
  const VehicleParams p;
  const ControlConfig c;
  for (double heading_deg : {0.0, 37.0, 90.0, 143.0, 180.0, -120.0}) {
    VelocityController v(c, p);
    const double h = DegToRad(heading_deg);
    const Eigen::Vector2d cmd(0.2 * std::cos(h), 0.2 * std::sin(h));
    const AttitudeSetpoint sp = v.Update(Level(), {cmd, -2.0});
    EXPECT_NEAR(WrapAngle(sp.yaw_rad - h), 0.0, 1e-12);  // Eq. 12: forward-facing
    const double alpha = std::cos(sp.yaw_rad), beta = std::sin(sp.yaw_rad), a = sp.thrust_n / p.mass_kg;
    EXPECT_NEAR(-(alpha * sp.pitch_rad + beta * sp.roll_rad) * a, c.k_vx * cmd.x(), 1e-9);
    EXPECT_NEAR(-(beta * sp.pitch_rad - alpha * sp.roll_rad) * a, c.k_vy * cmd.y(), 1e-9);
  }
}

TEST(VelocityController, LimitsAccelerationTiltAndThrust) {
  const VehicleParams p;
  ControlConfig c;
  VelocityController v(c, p);
  StateVector x = Level();
  x[kZ] = -40.0;  // far above the commanded 2 m: the thrust floor
  const AttitudeSetpoint sp = v.Update(x, {{30.0, -30.0}, -2.0});
  EXPECT_TRUE(v.flags().accel_limited);
  EXPECT_TRUE(v.flags().thrust_limited);
  EXPECT_NEAR(sp.thrust_n, c.thrust_min_ratio * p.mass_kg * p.gravity_mps2, 1e-12);
  EXPECT_LE(std::abs(sp.roll_rad), DegToRad(c.max_tilt_deg) + 1e-12);
  EXPECT_LE(std::abs(sp.pitch_rad), DegToRad(c.max_tilt_deg) + 1e-12);
  x[kZ] = 40.0;  // far below: the thrust ceiling
  EXPECT_NEAR(v.Update(x, {{0, 0}, -2.0}).thrust_n, c.thrust_max_ratio * p.mass_kg * p.gravity_mps2, 1e-12);
}

TEST(VelocityController, HoldsYawBelowTheHoldSpeed) {
  const VehicleParams p;
  const ControlConfig c;
  VelocityController v(c, p);
  v.Reset(1.0);
  EXPECT_DOUBLE_EQ(v.Update(Level(1.0), {{0.0, 0.0}, -2.0}).yaw_rad, 1.0);
  EXPECT_DOUBLE_EQ(v.Update(Level(1.0), {{-0.01, 0.01}, -2.0}).yaw_rad, 1.0);
  EXPECT_NEAR(v.Update(Level(1.0), {{0.0, 1.0}, -2.0}).yaw_rad, M_PI / 2, 1e-12);
  EXPECT_NEAR(v.Update(Level(1.0), {{0.0, 0.0}, -2.0}).yaw_rad, M_PI / 2, 1e-12);  // keeps the last
}

TEST(VelocityController, RepeatedCommandsGiveTheBitsOfAFreshController) {
  // The loop memoises atan2 and sincos on their arguments' bits. Against a controller built
  // afresh for each update (no memory but the held yaw): the same setpoint, bit for bit, through
  // repeats, changes, a yaw frame that moves, and signed zeros, where atan2(±0, −1) = ±π.
  const VehicleParams p;
  for (AttitudeFrame frame : {AttitudeFrame::kDesiredYaw, AttitudeFrame::kActualYaw}) {
    ControlConfig c;
    c.attitude_frame = frame;
    VelocityController memo(c, p);
    memo.Reset(0.3);
    double held = 0.3;
    const std::vector<Eigen::Vector2d> commands = {{1.0, 0.5}, {1.0, 0.5}, {-1.0, 0.0}, {-1.0, -0.0}, {-1.0, -0.0},
                                                   {-1.0, 0.0}, {0.0, 0.0}, {0.0, 1.0},  {0.0, 1.0},  {-0.0, 1.0},
                                                   {2.0, -1.5}, {0.0, 0.0}, {2.0, -1.5}, {1.0, 0.5}};
    for (std::size_t i = 0; i < commands.size(); ++i) {
      StateVector x = Level(0.1 * static_cast<double>(i % 3));
      x[kVx] = 0.2, x[kVy] = -0.1;
      const VelocityCommand cmd{commands[i], -2.0};
      VelocityController fresh(c, p);
      fresh.Reset(held);
      const AttitudeSetpoint a = memo.Update(x, cmd), b = fresh.Update(x, cmd);
      EXPECT_EQ(std::bit_cast<std::uint64_t>(a.yaw_rad), std::bit_cast<std::uint64_t>(b.yaw_rad)) << "update " << i;
      EXPECT_EQ(std::bit_cast<std::uint64_t>(a.roll_rad), std::bit_cast<std::uint64_t>(b.roll_rad)) << "update " << i;
      EXPECT_EQ(std::bit_cast<std::uint64_t>(a.pitch_rad), std::bit_cast<std::uint64_t>(b.pitch_rad)) << "update " << i;
      EXPECT_EQ(a.thrust_n, b.thrust_n);
      held = a.yaw_rad;
    }
    EXPECT_EQ(held, std::atan2(0.5, 1.0));
  }
}

}  // namespace
}  // namespace saa::engine
