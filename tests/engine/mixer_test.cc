#include "engine/mixer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <limits>
#include <random>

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

// The mixer's lane forms against its one-vehicle form, bit for bit (any NaN as one): demands
// from idle to beyond every limit, saturating roll/pitch, thrust and yaw alone and together, the
// lanes' vehicles different, special values in some lanes beside ordinary ones. Among them, a
// demand from flight whose roll/pitch fill the rotor range exactly, where rounding puts the
// thrust's lower bound above its upper one and only std::clamp's own arithmetic gives its bits.
template <typename V>
void ExpectMixerLanesAreTheOneVehicleForm() {
  constexpr int kWidth = kLaneCount<V>;
  const auto bits = [](double x) { return std::isnan(x) ? 0x7ff8000000000000u : std::bit_cast<std::uint64_t>(x); };
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double special[] = {0.0, -0.0, kInf, -kInf, std::numeric_limits<double>::quiet_NaN(), 4.9e-324, 1e300};
  VehicleParams params[kWidth];
  MixerConstants<V> c{};
  for (int k = 0; k < kWidth; ++k) {
    params[k].rotor_speed_min_radps = 20.0 * k, params[k].drag_factor_nms2 = 7.5e-7 * (1.0 + 0.1 * k);
    SetLane(c, k, Mixer(params[k]).constants());
  }
  std::mt19937_64 rng(29 + kWidth);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int reduced = 0, clipped = 0, yaw_reduced = 0;
  for (int trial = 0; trial < 100000; ++trial) {
    AllocationLanes<V> lanes{};
    Inputs demand[kWidth];
    for (int k = 0; k < kWidth; ++k) {
      const double w = Weight(params[k]);
      const double scale = trial % 4 == 0 ? 20.0 : trial % 4 == 1 ? 2.0 : 0.2;
      demand[k] = {w * (1.5 + 1.6 * unit(rng)), scale * unit(rng), scale * unit(rng), (trial % 3 == 0 ? 2.0 : 0.02) * unit(rng)};
      if (trial % 7 == 0) demand[k][static_cast<int>(rng() % 4)] = special[rng() % std::size(special)];
      if (trial == 1 && k == 0)
        demand[k] = {0x1.72f1dc5788fap+2, 0x1.140bc1519a82ap+3, -0x1.972c0da812f9p+3, 0x1.05616905f83b6p+1};
      for (int i = 0; i < 4; ++i) SetLane(lanes.demanded[i], k, demand[k][i]);
    }
    AllocateLanes(c, lanes);
    for (int k = 0; k < kWidth; ++k) {
      const Allocation one = Mixer(params[k]).Allocate(demand[k]);
      for (int i = 0; i < 4; ++i) {
        ASSERT_EQ(bits(GetLane(lanes.rotor_speeds[i], k)), bits(one.rotor_speeds_radps[i]))
            << trial << ", lane " << k << ", rotor " << i;
        ASSERT_EQ(bits(GetLane(lanes.applied[i], k)), bits(one.applied[i])) << trial << ", lane " << k << ", input " << i;
      }
      ASSERT_EQ(LaneSet(lanes.roll_pitch_reduced, k), one.roll_pitch_reduced) << trial;
      ASSERT_EQ(LaneSet(lanes.thrust_clipped, k), one.thrust_clipped) << trial;
      ASSERT_EQ(LaneSet(lanes.yaw_reduced, k), one.yaw_reduced) << trial;
      reduced += one.roll_pitch_reduced, clipped += one.thrust_clipped, yaw_reduced += one.yaw_reduced;
    }
  }
  EXPECT_GT(reduced, 1000) << "every limit was reached";
  EXPECT_GT(clipped, 1000);
  EXPECT_GT(yaw_reduced, 1000);
}

TEST(Mixer, TwoVehiclesSideBySideAreEachTheOneVehicleFormBitForBit) { ExpectMixerLanesAreTheOneVehicleForm<Double2>(); }

TEST(Mixer, FourVehiclesSideBySideAreEachTheOneVehicleFormBitForBit) { ExpectMixerLanesAreTheOneVehicleForm<Double4>(); }

}  // namespace
}  // namespace saa::engine
