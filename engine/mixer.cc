#include "engine/mixer.h"

namespace saa::engine {
Mixer::Mixer(const VehicleParams& p)
    : c_{p.thrust_factor_ns2,
         p.drag_factor_nms2,
         p.rotor_speed_min_radps * p.rotor_speed_min_radps,
         p.rotor_speed_max_radps * p.rotor_speed_max_radps,
         1.0 / (4.0 * p.thrust_factor_ns2),
         1.0 / (2.0 * p.thrust_factor_ns2),
         1.0 / (4.0 * p.drag_factor_nms2)} {}

Allocation Mixer::Allocate(const Inputs& demanded) const {
  AllocationLanes<double> a;
  for (int i = 0; i < 4; ++i) a.demanded[i] = demanded[i];
  AllocateLanes(c_, a);
  Allocation out;
  out.rotor_speeds_radps = {a.rotor_speeds[0], a.rotor_speeds[1], a.rotor_speeds[2], a.rotor_speeds[3]};
  out.applied = {a.applied[0], a.applied[1], a.applied[2], a.applied[3]};
  out.roll_pitch_reduced = a.roll_pitch_reduced != 0, out.thrust_clipped = a.thrust_clipped != 0;
  out.yaw_reduced = a.yaw_reduced != 0;
  return out;
}

Allocation Allocate(const VehicleParams& p, const Inputs& demanded) { return Mixer(p).Allocate(demanded); }

}  // namespace saa::engine
