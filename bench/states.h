#pragma once

// States the engine benchmarks start from: cruising at 1.3 m/s, slightly tilted and turning,
// with rotor speeds near hover; mixer demands; objects.

#include <array>
#include <cmath>

#include "engine/scenario.h"
#include "engine/vehicle.h"

namespace saa::engine {

inline StateVector Cruising() {
  StateVector x = StateVector::Zero();
  x[state::kZ] = -2.0;
  x[state::kVx] = 1.2;
  x[state::kVy] = 0.4;
  x[state::kRoll] = 0.05;
  x[state::kPitch] = -0.08;
  x[state::kYaw] = 0.3;
  x[state::kRollRate] = 0.3;
  x[state::kPitchRate] = -0.2;
  x[state::kYawRate] = 0.2;
  return x;
}

inline RotorSpeeds Rotors() {
  const double h = HoverRotorSpeed(VehicleParams{});
  return {1.01 * h, 0.99 * h, 1.02 * h, 0.98 * h};
}

/// 16 attitude-loop demands around hover, cycled by the mixer benchmarks; every fourth
/// saturates yaw.
inline std::array<Inputs, 16> MixerDemands() {
  const VehicleParams p;
  const double weight = p.mass_kg * p.gravity_mps2;
  std::array<Inputs, 16> demands;
  for (int i = 0; i < 16; ++i) {
    demands[static_cast<std::size_t>(i)] = {weight * (0.9 + 0.02 * i), 0.05 * std::sin(i), 0.05 * std::cos(i),
                                            (i % 4 == 0 ? 0.5 : 0.002) * std::sin(3.0 * i)};
  }
  return demands;
}

/// An object 20 m out at 2 m/s: straight, or turning at 15°/s while speeding up.
inline ObjectConfig BenchObject(bool turning) {
  ObjectConfig o;
  o.position_m = {20.0, -3.0};
  o.velocity_mps = {-2.0, 0.5};
  if (turning) o.turn_rate_deg_s = 15.0, o.acceleration_mps2 = 0.2;
  return o;
}

}  // namespace saa::engine
