#include "engine/vehicle.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace saa::engine {
namespace {

using namespace state;

TEST(Vehicle, HoverSpeedMatchesOs4Figure) {
  const VehicleParams p;
  EXPECT_NEAR(HoverRotorSpeed(p), std::sqrt(0.65 * 9.81 / (4 * 3.13e-5)), 1e-12);
  EXPECT_NEAR(HoverRotorSpeed(p), 225.7, 0.1);  // docs/model.md, "Vehicle": 225.7 rad/s
}

TEST(Vehicle, HoverThrustGivesZeroDerivative) {
  const VehicleParams p;
  StateVector x = StateVector::Zero();
  x[kZ] = -2.0;
  x[kYaw] = 1.0;
  const StateVector dx = Derivative(p, x, RotorSpeeds::Constant(HoverRotorSpeed(p)));
  EXPECT_LT(dx.norm(), 1e-12);
}

TEST(Vehicle, InputsFollowEq5) {
  const VehicleParams p;
  const RotorSpeeds w(200.0, 210.0, 220.0, 230.0);
  const Inputs u = InputsFromRotorSpeeds(p, w);
  const double b = p.thrust_factor_ns2, d = p.drag_factor_nms2;
  EXPECT_DOUBLE_EQ(u[0], b * (200.0 * 200 + 210.0 * 210 + 220.0 * 220 + 230.0 * 230));
  EXPECT_DOUBLE_EQ(u[1], b * (210.0 * 210 - 230.0 * 230));
  EXPECT_DOUBLE_EQ(u[2], b * (200.0 * 200 - 220.0 * 220));
  EXPECT_DOUBLE_EQ(u[3], d * (200.0 * 200 + 220.0 * 220 - 210.0 * 210 - 230.0 * 230));
}

TEST(Vehicle, GyroscopicTermsHaveEq2Signs) {
  // Equal thrust differential zero, but unequal spin directions: g(u) = ω1 − ω2 + ω3 − ω4 > 0.
  const VehicleParams p;
  const RotorSpeeds w(230.0, 220.0, 230.0, 220.0);
  const double g_u = 20.0;
  StateVector x = StateVector::Zero();
  x[kRollRate] = 0.5;
  x[kPitchRate] = 0.0;
  StateVector dx = Derivative(p, x, w);
  EXPECT_NEAR(dx[kPitchRate], +(p.rotor_inertia_kgm2 / p.inertia_y_kgm2) * 0.5 * g_u, 1e-12);
  x[kRollRate] = 0.0;
  x[kPitchRate] = 0.5;
  dx = Derivative(p, x, w);
  // Row 10 as corrected (docs/model.md, "Vehicle"): I_R / I_x, not I_R / I_R (which would be 1).
  EXPECT_NEAR(dx[kRollRate], -(p.rotor_inertia_kgm2 / p.inertia_x_kgm2) * 0.5 * g_u, 1e-12);
}

TEST(Vehicle, TiltedThrustAcceleratesInNedConvention) {
  // Positive roll (right side down) at yaw 0 accelerates east (+y); positive pitch (nose up)
  // accelerates south (−x).
  const VehicleParams p;
  const RotorSpeeds hover = RotorSpeeds::Constant(HoverRotorSpeed(p));
  StateVector x = StateVector::Zero();
  x[kRoll] = 0.1;
  EXPECT_NEAR(Derivative(p, x, hover)[kVy], p.gravity_mps2 * std::sin(0.1), 1e-12);
  x[kRoll] = 0.0;
  x[kPitch] = 0.1;
  EXPECT_NEAR(Derivative(p, x, hover)[kVx], -p.gravity_mps2 * std::sin(0.1), 1e-12);
}

TEST(Vehicle, Rk4IsExactForConstantVerticalAcceleration) {
  // Level attitude, constant rotor speeds: z(t) = z0 + a t² / 2 is a polynomial RK4 reproduces.
  const VehicleParams p;
  const RotorSpeeds w = RotorSpeeds::Constant(1.1 * HoverRotorSpeed(p));
  const double a = p.gravity_mps2 - 4 * p.thrust_factor_ns2 * w[0] * w[0] / p.mass_kg;
  StateVector x = StateVector::Zero();
  for (int i = 0; i < 1000; ++i) x = Rk4Step(p, x, w, 1e-3);
  EXPECT_NEAR(x[kZ], 0.5 * a * 1.0, 1e-12);
  EXPECT_NEAR(x[kVz], a * 1.0, 1e-12);
}

TEST(Vehicle, Rk4ErrorFallsAtFourthOrderForFreeRotation) {
  // Torque-free spin about a tilted axis exercises the Euler-rate coupling terms; the error
  // against a fine reference drops ≈ 16× per halving of the step.
  const VehicleParams p;
  const RotorSpeeds w = RotorSpeeds::Constant(HoverRotorSpeed(p));
  StateVector x0 = StateVector::Zero();
  x0[kRollRate] = 2.0;
  x0[kPitchRate] = -1.0;
  x0[kYawRate] = 3.0;
  const auto run = [&](double dt) {
    StateVector x = x0;
    for (int i = 0; i < std::lround(1.0 / dt); ++i) x = Rk4Step(p, x, w, dt);
    return x;
  };
  const StateVector ref = run(1.0 / 4096);
  const double e1 = (run(1.0 / 64) - ref).norm(), e2 = (run(1.0 / 128) - ref).norm();
  EXPECT_NEAR(e1 / e2, 16.0, 2.0);
}

// The textbook method on Derivative(): what Dynamics::Step rearranges.
StateVector TextbookRk4(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w, double dt,
                        const Eigen::Vector3d& f) {
  const StateVector k1 = Derivative(p, x, w, f);
  const StateVector k2 = Derivative(p, x + 0.5 * dt * k1, w, f);
  const StateVector k3 = Derivative(p, x + 0.5 * dt * k2, w, f);
  const StateVector k4 = Derivative(p, x + dt * k3, w, f);
  return x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

TEST(Vehicle, DynamicsStepIsTheTextbookRk4ToRounding) {
  // Random states over the whole flight envelope and beyond it: angles of many turns, body
  // rates from hover to a tumble (which takes SinCosOfSum's libm fallback), rotor speeds
  // anywhere in range, with and without an external force.
  using namespace state;
  const VehicleParams p;
  const Dynamics dynamics(p);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> unit(-1.0, 1.0), rotor(0.0, p.rotor_speed_max_radps);
  double worst = 0.0;
  for (int i = 0; i < 20000; ++i) {
    StateVector x;
    for (int j = 0; j < 6; ++j) x[j] = 30.0 * unit(rng);
    x[kRoll] = 1.2 * unit(rng), x[kPitch] = 1.2 * unit(rng), x[kYaw] = 40.0 * unit(rng);
    const double rate_scale = i % 4 == 0 ? 200.0 : 3.0;
    for (int j = kRollRate; j <= kYawRate; ++j) x[j] = rate_scale * unit(rng);
    const RotorSpeeds w(rotor(rng), rotor(rng), rotor(rng), rotor(rng));
    const Eigen::Vector3d f = i % 2 ? Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) : Eigen::Vector3d::Zero();
    const StateVector fast = dynamics.Step(x, w, 1e-3, f), reference = TextbookRk4(p, x, w, 1e-3, f);
    for (int j = 0; j < 12; ++j) worst = std::max(worst, std::abs(fast[j] - reference[j]) / std::max(1.0, std::abs(reference[j])));
  }
  // Each stage's trigonometry agrees with libm's to an ulp or two; a step moves the state by
  // dt times derivatives of order one, so the steps agree to a few ulps of the state.
  EXPECT_LT(worst, 1e-14);
}

}  // namespace
}  // namespace saa::engine
