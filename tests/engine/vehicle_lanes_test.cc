// The vehicle model's one source (engine/vehicle_lanes.h) in its three forms: two and four
// vehicles side by side give each vehicle, bit for bit, what the one-vehicle form gives it, over
// the whole input range and with special values in any lane, next to ordinary ones; and the
// one-vehicle form is Dynamics::Step and Derivative(). Bit for bit means every bit but a
// NaN's (Bits, below).

#include "engine/vehicle_lanes.h"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <string>

#include "engine/vehicle.h"

namespace saa::engine {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Values no flight reaches, and some on the kernels' branch points: signed zeros, infinities,
// a NaN, a subnormal, huge values, angles past FastSinCos's libm hand-over (2¹⁹), stage
// increments either side of SinCosOfSum's short-series and small-angle bounds.
constexpr double kSpecial[] = {0.0,      -0.0,     kInf, -kInf, kNaN,  4.9e-324, -1e-310, 1e308, -1e300,
                               524288.0, 524288.5, -3e6, 3.906, 3.907, 100.0,    -100.0,  1e5};

// The bits of x, any NaN as one: IEEE 754 leaves a NaN's sign and payload to the
// implementation, and compilers use that freedom (−(x)·a and −(x·a) are one operation to them),
// so a NaN's bits are not part of any result; every other value's are, the sign of zero too.
std::uint64_t Bits(double x) { return std::isnan(x) ? 0x7ff8000000000000u : std::bit_cast<std::uint64_t>(x); }

// One vehicle's inputs drawn from the whole range: positions and velocities of any size, angles
// of many turns, body rates from hover to a tumble (the trigonometry's lane-by-lane paths),
// rotor speeds anywhere in range and beyond, with or without a force; any entry, in some draws,
// a special value.
StepLanes<double> Draw(std::mt19937_64& rng, const VehicleParams& p) {
  std::uniform_real_distribution<double> unit(-1.0, 1.0), rotor(0.0, 1.2 * p.rotor_speed_max_radps);
  StepLanes<double> s{};
  for (int j = 0; j < 6; ++j) s.x[j] = 100.0 * unit(rng);
  const std::uint64_t kind = rng() % 6;
  const double angle_scale = kind == 0 ? 1e6 : 3.0, rate_scale = kind == 1 ? 300.0 : kind == 2 ? 5.0 : 0.5;
  for (int j = 6; j < 9; ++j) s.x[j] = angle_scale * unit(rng);
  for (int j = 9; j < 12; ++j) s.x[j] = rate_scale * unit(rng);
  RotorSpeeds w;
  for (int j = 0; j < 4; ++j) w[j] = rotor(rng);
  if (rng() % 8 == 0) w[static_cast<int>(rng() % 4)] = kSpecial[rng() % std::size(kSpecial)];
  if (rng() % 4 == 0) s.x[rng() % 12] = kSpecial[rng() % std::size(kSpecial)];
  if (rng() % 16 == 0) {
    for (double& x : s.x) x = rng() % 2 ? 0.0 : -0.0;
  }
  const Inputs u = InputsFromRotorSpeeds(p, w);
  for (int j = 0; j < 4; ++j) s.w[j] = w[j], s.u[j] = u[j];
  if (rng() % 2 == 0) {
    for (double& f : s.f) f = 2.0 * unit(rng);
    if (rng() % 8 == 0) s.f[rng() % 3] = kSpecial[rng() % std::size(kSpecial)];
  }
  return s;
}

// V's lanes, each a vehicle drawn alone, against T = double on each, bit for bit.
template <typename V>
void ExpectLanesAreTheOneVehicleForm() {
  constexpr int kWidth = kLaneCount<V>;
  std::mt19937_64 rng(17 + kWidth);
  // Each lane its own vehicle: the parameters differ between lanes too.
  VehicleParams params[kWidth];
  VehicleConstants<V> c{};
  for (int k = 0; k < kWidth; ++k) {
    params[k].mass_kg = 0.65 + 0.1 * k, params[k].inertia_z_kgm2 = 1.3e-2 + 1e-3 * k;
    SetLane(c, k, ConstantsOf(params[k]));
  }
  int special_lanes = 0;
  for (int trial = 0; trial < 50000; ++trial) {
    StepLanes<double> one[kWidth];
    StepLanes<V> lanes{};
    V dt{};
    for (int k = 0; k < kWidth; ++k) {
      one[k] = Draw(rng, params[k]);
      SetLane(lanes, k, one[k]);
      SetLane(dt, k, trial % 3 == 0 ? 1e-3 : 2.5e-4 * (k + 1));
    }
    Rk4Lanes(c, lanes, dt);
    V sin[3], cos[3], dx[12];
    for (int a = 0; a < 3; ++a) {
      for (int k = 0; k < kWidth; ++k)
        SetLane(sin[a], k, std::sin(one[k].x[6 + a])), SetLane(cos[a], k, std::cos(one[k].x[6 + a]));
    }
    DerivativeLanes(c, lanes.x, lanes.w, lanes.u, lanes.f, sin, cos, dx);
    for (int k = 0; k < kWidth; ++k) {
      const double dt_k = GetLane(dt, k);
      StepLanes<double> alone = one[k];
      Rk4Lanes(ConstantsOf(params[k]), alone, dt_k);
      double sin_k[3], cos_k[3], dx_k[12];
      for (int a = 0; a < 3; ++a) sin_k[a] = GetLane(sin[a], k), cos_k[a] = GetLane(cos[a], k);
      DerivativeLanes(ConstantsOf(params[k]), alone.x, alone.w, alone.u, alone.f, sin_k, cos_k, dx_k);
      bool special = false;
      for (int j = 0; j < 12; ++j) {
        special |= !std::isfinite(alone.next[j]);
        ASSERT_EQ(Bits(GetLane(lanes.next[j], k)), Bits(alone.next[j]))
            << "lane " << k << " of " << kWidth << ", trial " << trial << ", state entry " << j;
        ASSERT_EQ(Bits(GetLane(dx[j], k)), Bits(dx_k[j])) << "derivative, lane " << k << ", trial " << trial << ", entry " << j;
      }
      special_lanes += special;
    }
  }
  EXPECT_GT(special_lanes, 1000) << "special values reached the results";
}

TEST(VehicleLanes, TwoVehiclesSideBySideAreEachTheOneVehicleFormBitForBit) { ExpectLanesAreTheOneVehicleForm<Double2>(); }

TEST(VehicleLanes, FourVehiclesSideBySideAreEachTheOneVehicleFormBitForBit) { ExpectLanesAreTheOneVehicleForm<Double4>(); }

// The one-vehicle form is what the simulation flies (Dynamics::Step) and Eq. 4 itself
// (Derivative(), with libm's trigonometry); and without a force its f is exactly 0.
TEST(VehicleLanes, TheOneVehicleFormIsDynamicsStepAndDerivative) {
  const VehicleParams p;
  const Dynamics dynamics(p);
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 20000; ++trial) {
    StepLanes<double> s = Draw(rng, p);
    StateVector x;
    RotorSpeeds w;
    Inputs u;
    for (int j = 0; j < 12; ++j) x[j] = s.x[j];
    for (int j = 0; j < 4; ++j) w[j] = s.w[j], u[j] = s.u[j];
    const Eigen::Vector3d force =
        trial % 2 ? Eigen::Vector3d(Eigen::Vector3d(s.f[0], s.f[1], s.f[2]) * p.mass_kg) : Eigen::Vector3d::Zero();
    StepLanes<double> loaded;
    dynamics.Load(x, w, u, force, loaded);
    if (trial % 2 == 0) {
      for (const double f : loaded.f) ASSERT_EQ(Bits(f), Bits(0.0));
    }
    Rk4Lanes(dynamics.constants(), loaded, 1e-3);
    const StateVector step = dynamics.Step(x, w, 1e-3, force);
    for (int j = 0; j < 12; ++j) ASSERT_EQ(Bits(step[j]), Bits(loaded.next[j])) << trial << ", entry " << j;

    double sin[3], cos[3], dx[12];
    for (int a = 0; a < 3; ++a) sin[a] = std::sin(x[6 + a]), cos[a] = std::cos(x[6 + a]);
    double f[3];
    for (int a = 0; a < 3; ++a) f[a] = force[a] / p.mass_kg;
    DerivativeLanes(ConstantsOf(p), loaded.x, loaded.w, loaded.u, f, sin, cos, dx);
    const StateVector d = Derivative(p, x, w, force);
    for (int j = 0; j < 12; ++j) ASSERT_EQ(Bits(d[j]), Bits(dx[j])) << trial << ", entry " << j;
  }
}

}  // namespace
}  // namespace saa::engine
