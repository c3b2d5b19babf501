#include "engine/mixer.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

namespace saa::engine {
namespace {

double Weight(const VehicleParams& p) { return p.mass_kg * p.gravity_mps2; }

TEST(Mixer, InvertsEq5ExactlyWithinLimits) {
  const VehicleParams p;
  const Inputs demanded(1.1 * Weight(p), 0.3, -0.2, 0.02);
  const Allocation a = Allocate(p, demanded);
  EXPECT_FALSE(a.yaw_reduced || a.thrust_clipped || a.roll_pitch_reduced);
  EXPECT_LT((a.applied - demanded).norm(), 1e-12);
}

TEST(Mixer, HoverGivesEqualSpeedsAtSqrtMgOver4b) {
  const VehicleParams p;
  const Allocation a = Allocate(p, {Weight(p), 0, 0, 0});
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(a.rotor_speeds_radps[i], std::sqrt(Weight(p) / (4 * p.thrust_factor_ns2)), 1e-9);
}

TEST(Mixer, LargeYawDemandReducesYawTorqueOnly) {
  // The case docs/model.md, "Mixer", warns about: a naive per-rotor clamp would change thrust and roll/pitch.
  const VehicleParams p;
  const Inputs demanded(Weight(p), 0.2, -0.1, 4.0);  // yaw torque far beyond the ~0.15 N m limit
  const Allocation a = Allocate(p, demanded);
  EXPECT_TRUE(a.yaw_reduced);
  EXPECT_FALSE(a.thrust_clipped);
  EXPECT_NEAR(a.applied[0], demanded[0], 1e-9);
  EXPECT_NEAR(a.applied[1], demanded[1], 1e-9);
  EXPECT_NEAR(a.applied[2], demanded[2], 1e-9);
  EXPECT_GT(a.applied[3], 0.0);
  EXPECT_LT(a.applied[3], demanded[3]);
  // The yaw kept is the most that fits: some rotor sits on a limit.
  const double s_max = p.rotor_speed_max_radps, s_min = p.rotor_speed_min_radps;
  const double top = a.rotor_speeds_radps.maxCoeff(), bottom = a.rotor_speeds_radps.minCoeff();
  EXPECT_TRUE(std::abs(top - s_max) < 1e-6 || std::abs(bottom - s_min) < 1e-6);

  // For contrast, the naive clamp of each rotor's speed: the thrust it produces is wrong.
  const double b = p.thrust_factor_ns2, d = p.drag_factor_nms2;
  RotorSpeeds naive;
  const double t = demanded[0] / (4 * b), y = demanded[3] / (4 * d);
  const double s[4] = {t + demanded[2] / (2 * b) + y, t + demanded[1] / (2 * b) - y, t - demanded[2] / (2 * b) + y,
                       t - demanded[1] / (2 * b) - y};
  for (int i = 0; i < 4; ++i) naive[i] = std::sqrt(std::clamp(s[i], s_min * s_min, s_max * s_max));
  EXPECT_GT(InputsFromRotorSpeeds(p, naive)[0], 1.5 * demanded[0]);
}

TEST(Mixer, ThrustBeyondRotorLimitsClampsSpeedsAndRecomputesInputs) {
  const VehicleParams p;
  for (const Inputs& demanded : {Inputs(10.0 * Weight(p), 0, 0, 0), Inputs(-1.0, 0, 0, 0),
                                 Inputs(5.0 * Weight(p), 2.0, 0.0, 0.5)}) {
    const Allocation a = Allocate(p, demanded);
    for (int i = 0; i < 4; ++i) {
      EXPECT_GE(a.rotor_speeds_radps[i], p.rotor_speed_min_radps);
      EXPECT_LE(a.rotor_speeds_radps[i], p.rotor_speed_max_radps + 1e-9);
    }
    EXPECT_LT((a.applied - InputsFromRotorSpeeds(p, a.rotor_speeds_radps)).norm(), 1e-12);
    EXPECT_TRUE(a.thrust_clipped || a.roll_pitch_reduced);
  }
  // All rotors at ω_max: the thrust saturates at 4 b ω_max².
  const Allocation full = Allocate(p, {10.0 * Weight(p), 0, 0, 0});
  EXPECT_NEAR(full.applied[0], 4 * p.thrust_factor_ns2 * std::pow(p.rotor_speed_max_radps, 2), 1e-9);
}

TEST(Mixer, RollPitchKeepPriorityOverThrust) {
  // Low thrust with a large roll demand: the mixer raises the collective rather than lose roll.
  const VehicleParams p;
  const Inputs demanded(0.2 * Weight(p), 2.0, 0.0, 0.0);
  const Allocation a = Allocate(p, demanded);
  EXPECT_TRUE(a.thrust_clipped);
  EXPECT_FALSE(a.roll_pitch_reduced);
  EXPECT_NEAR(a.applied[1], demanded[1], 1e-9);
  EXPECT_GT(a.applied[0], demanded[0]);
}

}  // namespace
}  // namespace saa::engine
