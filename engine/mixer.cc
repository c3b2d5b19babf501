#include "engine/mixer.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "engine/simd.h"

namespace saa::engine {
namespace {

// Largest k in [0, 1] with lo <= base + k * delta <= hi, given lo <= base <= hi.
double LargestFeasibleScale(double base, double delta, double lo, double hi) {
  if (delta > 0.0) return std::clamp((hi - base) / delta, 0.0, 1.0);
  if (delta < 0.0) return std::clamp((lo - base) / delta, 0.0, 1.0);
  return 1.0;
}

// The largest fraction of the yaw share delta_i that fits on every rotor i, whose squared speed
// is s_i before yaw and full_i = s_i + delta_i with all of it: rotor by rotor, for those that
// cannot take their full share (the rest need no division).
double YawFraction(const double (&s)[4], const double (&full)[4], const double (&delta)[4], double lo, double hi) {
  double k = 1.0;
  for (int i = 0; i < 4; ++i) {
    if (full[i] > hi || full[i] < lo) k = std::min(k, LargestFeasibleScale(s[i], delta[i], lo, hi));
  }
  return k;
}

}  // namespace

Mixer::Mixer(const VehicleParams& p)
    : b_(p.thrust_factor_ns2),
      d_(p.drag_factor_nms2),
      s_min_(p.rotor_speed_min_radps * p.rotor_speed_min_radps),
      s_max_(p.rotor_speed_max_radps * p.rotor_speed_max_radps),
      inv_four_b_(1.0 / (4.0 * p.thrust_factor_ns2)),
      inv_two_b_(1.0 / (2.0 * p.thrust_factor_ns2)),
      inv_four_d_(1.0 / (4.0 * p.drag_factor_nms2)) {}

Allocation Mixer::Allocate(const Inputs& demanded) const {
  Allocation out;
  const double s_min = s_min_, s_max = s_max_;

  // Eq. 5 inverted in squared speeds s_i = ω_i²: s = T + a_i (roll/pitch) ± y (yaw).
  double collective = demanded[0] * inv_four_b_;
  const double roll_s = demanded[1] * inv_two_b_, pitch_s = demanded[2] * inv_two_b_;
  double roll_pitch[4] = {pitch_s, roll_s, -pitch_s, -roll_s};
  const double yaw = demanded[3] * inv_four_d_;
  constexpr double kYawSign[4] = {1.0, -1.0, 1.0, -1.0};

  // Roll/pitch first: if the differential alone exceeds the rotor range, scale it down.
  double hi = std::max(std::max(roll_pitch[0], roll_pitch[1]), std::max(roll_pitch[2], roll_pitch[3]));
  double lo = std::min(std::min(roll_pitch[0], roll_pitch[1]), std::min(roll_pitch[2], roll_pitch[3]));
  if (const double spread = hi - lo; spread > s_max - s_min) {
    const double k = (s_max - s_min) / spread;
    for (double& v : roll_pitch) v *= k;
    hi *= k, lo *= k;
    out.roll_pitch_reduced = true;
  }
  // Then thrust: the collective closest to the demand that keeps every rotor within limits.
  const double t = std::clamp(collective, s_min - lo, s_max - hi);
  if (t != collective) out.thrust_clipped = true;
  collective = t;
#if defined(__AVX__)
  // The four rotors in the lanes of one register: the same operations per rotor as one at a
  // time, so the same bits.
  using V = Double4;
  const V lo4 = {s_min, s_min, s_min, s_min}, hi4 = {s_max, s_max, s_max, s_max};
  const V sign = {kYawSign[0], kYawSign[1], kYawSign[2], kYawSign[3]};
  const V s4 = collective + V{roll_pitch[0], roll_pitch[1], roll_pitch[2], roll_pitch[3]};

  // Yaw last: the largest fraction of the demanded yaw that still fits on every rotor. A
  // rotor that takes its full share within limits needs no division.
  double k = 1.0;
  const V delta = yaw * sign, full = s4 + delta;
  const Int4 outside = std::bit_cast<Int4>(full > hi4) | std::bit_cast<Int4>(full < lo4);
  if ((outside[0] | outside[1] | outside[2] | outside[3]) != 0) {  // rotor by rotor, from the lanes' values
    k = YawFraction({s4[0], s4[1], s4[2], s4[3]}, {full[0], full[1], full[2], full[3]},
                    {delta[0], delta[1], delta[2], delta[3]}, s_min, s_max);
  }
  if (k < 1.0) out.yaw_reduced = true;
  const double y = k * yaw;
  // std::clamp(v, s_min, s_max), lane by lane: v < lo ? lo : (hi < v ? hi : v).
  const V v = s4 + y * sign;
  const V w = Sqrt(Select(std::bit_cast<Int4>(v < lo4), lo4, Select(std::bit_cast<Int4>(hi4 < v), hi4, v)));
  out.rotor_speeds_radps = {w[0], w[1], w[2], w[3]};
#else
  // Rotors 0 and 1 in the lanes of one register, 2 and 3 in another: the same operations per
  // rotor as one at a time, so the same bits.
  using V = Double2;
  const V lo2 = {s_min, s_min}, hi2 = {s_max, s_max}, sign = {kYawSign[0], kYawSign[1]};
  const V s01 = collective + V{roll_pitch[0], roll_pitch[1]}, s23 = collective + V{roll_pitch[2], roll_pitch[3]};

  // Yaw last: the largest fraction of the demanded yaw that still fits on every rotor. A
  // rotor that takes its full share within limits needs no division.
  double k = 1.0;
  const V delta = yaw * sign, full01 = s01 + delta, full23 = s23 + delta;
  const Int2 outside = (std::bit_cast<Int2>(full01 > hi2) | std::bit_cast<Int2>(full01 < lo2)) |
                       (std::bit_cast<Int2>(full23 > hi2) | std::bit_cast<Int2>(full23 < lo2));
  if ((outside[0] | outside[1]) != 0) {  // rotor by rotor, from the lanes' values
    k = YawFraction({s01[0], s01[1], s23[0], s23[1]}, {full01[0], full01[1], full23[0], full23[1]},
                    {delta[0], delta[1], delta[0], delta[1]}, s_min, s_max);
  }
  if (k < 1.0) out.yaw_reduced = true;
  const double y = k * yaw;
  // std::clamp(v, s_min, s_max), lane by lane: v < lo ? lo : (hi < v ? hi : v).
  const auto clamp = [&](V v) { return Select(std::bit_cast<Int2>(v < lo2), lo2, Select(std::bit_cast<Int2>(hi2 < v), hi2, v)); };
  const V w01 = Sqrt(clamp(s01 + y * sign)), w23 = Sqrt(clamp(s23 + y * sign));
  out.rotor_speeds_radps = {w01[0], w01[1], w23[0], w23[1]};
#endif
  out.applied = InputsFromRotorSpeeds(b_, d_, out.rotor_speeds_radps);
  return out;
}

Allocation Allocate(const VehicleParams& p, const Inputs& demanded) { return Mixer(p).Allocate(demanded); }

}  // namespace saa::engine
