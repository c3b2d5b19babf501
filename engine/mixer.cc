#include "engine/mixer.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace saa::engine {
namespace {

// Largest k in [0, 1] with lo <= base + k * delta <= hi, given lo <= base <= hi.
double LargestFeasibleScale(double base, double delta, double lo, double hi) {
  if (delta > 0.0) return std::clamp((hi - base) / delta, 0.0, 1.0);
  if (delta < 0.0) return std::clamp((lo - base) / delta, 0.0, 1.0);
  return 1.0;
}

}  // namespace

Allocation Allocate(const VehicleParams& p, const Inputs& demanded) {
  Allocation out;
  const double b = p.thrust_factor_ns2;
  const double s_min = p.rotor_speed_min_radps * p.rotor_speed_min_radps;
  const double s_max = p.rotor_speed_max_radps * p.rotor_speed_max_radps;

  // Eq. 5 inverted in squared speeds s_i = ω_i²: s = T + a_i (roll/pitch) ± y (yaw).
  double collective = demanded[0] / (4.0 * b);
  Eigen::Vector4d roll_pitch(demanded[2] / (2.0 * b), demanded[1] / (2.0 * b),
                             -demanded[2] / (2.0 * b), -demanded[1] / (2.0 * b));
  const double yaw = demanded[3] / (4.0 * p.drag_factor_nms2);
  const Eigen::Vector4d yaw_sign(1.0, -1.0, 1.0, -1.0);

  // Roll/pitch first: if the differential alone exceeds the rotor range, scale it down.
  const double spread = roll_pitch.maxCoeff() - roll_pitch.minCoeff();
  if (spread > s_max - s_min) {
    roll_pitch *= (s_max - s_min) / spread;
    out.roll_pitch_reduced = true;
  }
  // Then thrust: the collective closest to the demand that keeps every rotor within limits.
  const double t_lo = s_min - roll_pitch.minCoeff();
  const double t_hi = s_max - roll_pitch.maxCoeff();
  const double t = std::clamp(collective, t_lo, t_hi);
  if (t != collective) out.thrust_clipped = true;
  collective = t;
  Eigen::Vector4d s = Eigen::Vector4d::Constant(collective) + roll_pitch;

  // Yaw last: the largest fraction of the demanded yaw that still fits on every rotor.
  double k = 1.0;
  for (int i = 0; i < 4; ++i) k = std::min(k, LargestFeasibleScale(s[i], yaw * yaw_sign[i], s_min, s_max));
  if (k < 1.0) out.yaw_reduced = true;
  s += (k * yaw) * yaw_sign;

  for (int i = 0; i < 4; ++i) out.rotor_speeds_radps[i] = std::sqrt(std::clamp(s[i], s_min, s_max));
  out.applied = InputsFromRotorSpeeds(p, out.rotor_speeds_radps);
  return out;
}

}  // namespace saa::engine
