#pragma once

#include "engine/vehicle.h"

namespace saa::engine {

/// Result of inverting Eq. 5 within the rotor limits.
struct Allocation {
  RotorSpeeds rotor_speeds_radps = RotorSpeeds::Zero();
  Inputs applied = Inputs::Zero();  ///< Eq. 5 recomputed from the speeds actually applied
  bool roll_pitch_reduced = false;  ///< the roll/pitch demand alone did not fit and was scaled
  bool thrust_clipped = false;      ///< thrust moved to make room for roll/pitch
  bool yaw_reduced = false;         ///< yaw torque scaled down to fit (the usual case)
};

/// Rotor speeds for the demanded inputs, saturating with an autopilot mixer's priorities
/// (docs/model.md, "Mixer"): roll/pitch torque first, then collective thrust, yaw torque last. Works in squared
/// speeds, where Eq. 5 is linear; `applied` is what the clamped speeds really produce.
/// Construct once per vehicle; Allocate() is the per-step call.
class Mixer {
 public:
  explicit Mixer(const VehicleParams& p);
  Allocation Allocate(const Inputs& demanded) const;

 private:
  double b_, d_;           // thrust and drag factors
  double s_min_, s_max_;  // rotor limits in squared speed
  double inv_four_b_, inv_two_b_, inv_four_d_;  // 1 / 4b, 1 / 2b, 1 / 4d
};

/// Mixer(p).Allocate(demanded).
Allocation Allocate(const VehicleParams& p, const Inputs& demanded);

}  // namespace saa::engine
