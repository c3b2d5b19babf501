#pragma once

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "engine/simd.h"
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

/// The mixer's constants, one vehicle per lane (T as in engine/vehicle_lanes.h).
template <typename T>
struct MixerConstants {
  T b, d;                               // thrust and drag factors
  T s_min, s_max;                       // rotor limits in squared speed
  T inv_four_b, inv_two_b, inv_four_d;  // 1 / 4b, 1 / 2b, 1 / 4d
};

/// One allocation per lane: the demanded inputs in, the rotor speeds, applied inputs and flags
/// (all ones in a lane where set) out.
template <typename T>
struct AllocationLanes {
  T demanded[4];
  T rotor_speeds[4];
  T applied[4];
  typename Lanes<T>::Int roll_pitch_reduced, thrust_clipped, yaw_reduced;
};

/// Lane `lane` of `to` set to one vehicle's mixer constants.
template <typename T>
inline void SetLane(MixerConstants<T>& to, int lane, const MixerConstants<double>& from) {
  SetLane(to.b, lane, from.b), SetLane(to.d, lane, from.d);
  SetLane(to.s_min, lane, from.s_min), SetLane(to.s_max, lane, from.s_max);
  SetLane(to.inv_four_b, lane, from.inv_four_b), SetLane(to.inv_two_b, lane, from.inv_two_b);
  SetLane(to.inv_four_d, lane, from.inv_four_d);
}

/// Whether a flag is set in lane `lane` of a mask.
template <typename I>
[[gnu::always_inline]] inline bool LaneSet(const I& mask, int lane) {
  if constexpr (std::is_integral_v<I>) {
    return mask != 0;
  } else {
    return mask[lane] != 0;
  }
}

/// Rotor speeds for the demanded inputs, saturating with an autopilot mixer's priorities
/// (docs/model.md, "Mixer"): roll/pitch torque first, then collective thrust, yaw torque last. Works in squared
/// speeds, where Eq. 5 is linear; `applied` is what the clamped speeds really produce.
/// Construct once per vehicle; Allocate() is the per-step call.
class Mixer {
 public:
  explicit Mixer(const VehicleParams& p);
  /// AllocateLanes for one vehicle.
  Allocation Allocate(const Inputs& demanded) const;
  const MixerConstants<double>& constants() const { return c_; }

 private:
  MixerConstants<double> c_;
};

namespace mixer_internal {

// a < b per lane, as all ones or zero.
template <typename T>
[[gnu::always_inline]] inline typename Lanes<T>::Int Less(T a, T b) {
  if constexpr (std::is_same_v<T, double>) {
    return a < b ? -1 : 0;
  } else {
    return a < b;
  }
}
// a != b per lane (true for a NaN).
template <typename T>
[[gnu::always_inline]] inline typename Lanes<T>::Int NotEqual(T a, T b) {
  if constexpr (std::is_same_v<T, double>) {
    return a != b ? -1 : 0;
  } else {
    return a != b;
  }
}
template <typename T>
[[gnu::always_inline]] inline T Pick(typename Lanes<T>::Int mask, T a, T b) {
  if constexpr (std::is_same_v<T, double>) {
    return mask ? a : b;
  } else {
    return Select(mask, a, b);
  }
}
template <typename T>
[[gnu::always_inline]] inline T SquareRoot(T v) {
  if constexpr (std::is_same_v<T, double>) {
    return std::sqrt(v);
  } else {
    return Sqrt(v);
  }
}
// std::max and std::min as the standard defines them, lane by lane; std::clamp as libstdc++
// computes it, min(max(v, lo), hi) (which matters when rounding puts lo above hi), and the
// rotors' clamp v < lo ? lo : (hi < v ? hi : v).
template <typename T>
[[gnu::always_inline]] inline T Max(T a, T b) {
  return Pick(Less(a, b), b, a);
}
template <typename T>
[[gnu::always_inline]] inline T Min(T a, T b) {
  return Pick(Less(b, a), b, a);
}
template <typename T>
[[gnu::always_inline]] inline T Clamp(T v, T lo, T hi) {
  return Min(Max(v, lo), hi);
}
template <typename T>
[[gnu::always_inline]] inline T ClampRotor(T v, T lo, T hi) {
  return Pick(Less(v, lo), lo, Pick(Less(hi, v), hi, v));
}

// Largest k in [0, 1] with lo <= base + k * delta <= hi, given lo <= base <= hi.
inline double LargestFeasibleScale(double base, double delta, double lo, double hi) {
  if (delta > 0.0) return std::clamp((hi - base) / delta, 0.0, 1.0);
  if (delta < 0.0) return std::clamp((lo - base) / delta, 0.0, 1.0);
  return 1.0;
}

}  // namespace mixer_internal

/// Mixer::Allocate for one vehicle per lane, each lane the operations of the one-vehicle form
/// (T = double) in its order, so its bits (tests/engine/mixer_test.cc).
template <typename T>
[[gnu::always_inline]] inline void AllocateLanes(const MixerConstants<T>& c, AllocationLanes<T>& a) {
  using namespace mixer_internal;
  using I = typename Lanes<T>::Int;
  // Eq. 5 inverted in squared speeds s_i = ω_i²: s = T + a_i (roll/pitch) ± y (yaw).
  T collective = a.demanded[0] * c.inv_four_b;
  const T roll_s = a.demanded[1] * c.inv_two_b, pitch_s = a.demanded[2] * c.inv_two_b;
  T roll_pitch[4] = {pitch_s, roll_s, -pitch_s, -roll_s};
  const T yaw = a.demanded[3] * c.inv_four_d;
  constexpr double kYawSign[4] = {1.0, -1.0, 1.0, -1.0};

  // Roll/pitch first: if the differential alone exceeds the rotor range, scale it down.
  T hi = Max(Max(roll_pitch[0], roll_pitch[1]), Max(roll_pitch[2], roll_pitch[3]));
  T lo = Min(Min(roll_pitch[0], roll_pitch[1]), Min(roll_pitch[2], roll_pitch[3]));
  const T range = c.s_max - c.s_min, spread = hi - lo;
  a.roll_pitch_reduced = Less(range, spread);
  if (AnyLane(a.roll_pitch_reduced)) {
    const T k = range / spread;
    for (T& v : roll_pitch) v = Pick(a.roll_pitch_reduced, v * k, v);
    hi = Pick(a.roll_pitch_reduced, hi * k, hi), lo = Pick(a.roll_pitch_reduced, lo * k, lo);
  }
  // Then thrust: the collective closest to the demand that keeps every rotor within limits.
  const T t = Clamp(collective, c.s_min - lo, c.s_max - hi);
  a.thrust_clipped = NotEqual(t, collective);
  collective = t;

  // Yaw last: the largest fraction of the demanded yaw that still fits on every rotor. A rotor
  // that takes its full share within limits needs no division.
  T s[4], delta[4], full[4];
  I outside = I{} & 0;
  for (int i = 0; i < 4; ++i) {
    s[i] = collective + roll_pitch[i];
    delta[i] = yaw * kYawSign[i], full[i] = s[i] + delta[i];
    outside = outside | Less(c.s_max, full[i]) | Less(full[i], c.s_min);
  }
  T k = T{} + 1.0;
  if (AnyLane(outside)) {  // rotor by rotor, in the lanes that need it
    for (int lane = 0; lane < Lanes<T>::kCount; ++lane) {
      double fraction = 1.0;
      const double s_min = GetLane(c.s_min, lane), s_max = GetLane(c.s_max, lane);
      for (int i = 0; i < 4; ++i) {
        const double f = GetLane(full[i], lane);
        if (f > s_max || f < s_min) {
          fraction = std::min(fraction, LargestFeasibleScale(GetLane(s[i], lane), GetLane(delta[i], lane), s_min, s_max));
        }
      }
      SetLane(k, lane, fraction);
    }
  }
  a.yaw_reduced = Less(k, T{} + 1.0);
  const T y = k * yaw;
  for (int i = 0; i < 4; ++i) a.rotor_speeds[i] = SquareRoot(ClampRotor(s[i] + y * kYawSign[i], c.s_min, c.s_max));
  // Eq. 5 from the speeds applied (InputsFromRotorSpeeds).
  const T s0 = a.rotor_speeds[0] * a.rotor_speeds[0], s1 = a.rotor_speeds[1] * a.rotor_speeds[1];
  const T s2 = a.rotor_speeds[2] * a.rotor_speeds[2], s3 = a.rotor_speeds[3] * a.rotor_speeds[3];
  a.applied[0] = c.b * (s0 + s1 + s2 + s3);
  a.applied[1] = c.b * (s1 - s3);
  a.applied[2] = c.b * (s0 - s2);
  a.applied[3] = c.d * (s0 + s2 - s1 - s3);
}

/// Mixer(p).Allocate(demanded).
Allocation Allocate(const VehicleParams& p, const Inputs& demanded);

}  // namespace saa::engine
