#pragma once

// The vehicle model, written once for one vehicle or several side by side. T is double (one
// vehicle), Double2 (two: one SSE2 register per quantity) or Double4 (four: one AVX register);
// each lane holds one vehicle and does exactly the operations, in exactly the order, that the
// scalar expression does, so every lane's result is the bits T = double gives for that vehicle
// (tests/engine/vehicle_lanes_test.cc checks it, special values in every lane). Dynamics::Step
// is T = double; a batch of encounters flown in lockstep steps its vehicles with the vector types.

#include <type_traits>

#include "engine/simd.h"
#include "engine/trig.h"

namespace saa::engine {

/// Eq. 4's constants with the parameters divided out, one vehicle per lane.
template <typename T>
struct VehicleConstants {
  T mass_kg, gravity_mps2, inertia_z_kgm2;
  T i1, i2, i3;      // Euler's cross-coupling ratios (I_y − I_z)/I_x, (I_z − I_x)/I_y, (I_x − I_y)/I_z
  T gyro_x, gyro_y;  // I_R / I_x, I_R / I_y
  T arm_x, arm_y;    // L / I_x, L / I_y
};

/// One RK4 step's inputs and result, a quantity per lane vector (the state's index order).
template <typename T>
struct StepLanes {
  T x[12];  ///< the state at the start of the step (StateVector's order)
  T w[4];   ///< rotor speeds, held over the step
  T u[4];   ///< InputsFromRotorSpeeds(w): the mixer's `applied`
  T f[3];   ///< external force over mass (exactly 0 without one)
  T next[12];
};

/// How many vehicles a T holds, and lane i of a T as a double.
template <typename T>
inline constexpr int kLaneCount = Lanes<T>::kCount;
template <typename T>
[[gnu::always_inline]] inline void SetLane(T& v, int i, double x) {
  if constexpr (std::is_same_v<T, double>) {
    v = x;
  } else {
    v[i] = x;
  }
}
template <typename T>
[[gnu::always_inline]] inline double GetLane(const T& v, int i) {
  if constexpr (std::is_same_v<T, double>) {
    return v;
  } else {
    return v[i];
  }
}

/// Lane `lane` of `to` set to one vehicle's inputs (its constants, its step).
template <typename T>
inline void SetLane(VehicleConstants<T>& to, int lane, const VehicleConstants<double>& from) {
  SetLane(to.mass_kg, lane, from.mass_kg), SetLane(to.gravity_mps2, lane, from.gravity_mps2);
  SetLane(to.inertia_z_kgm2, lane, from.inertia_z_kgm2);
  SetLane(to.i1, lane, from.i1), SetLane(to.i2, lane, from.i2), SetLane(to.i3, lane, from.i3);
  SetLane(to.gyro_x, lane, from.gyro_x), SetLane(to.gyro_y, lane, from.gyro_y);
  SetLane(to.arm_x, lane, from.arm_x), SetLane(to.arm_y, lane, from.arm_y);
}

/// Lane `lane` of `to` set to one vehicle's step inputs (its result is GetLane of each `next`).
template <typename T>
inline void SetLane(StepLanes<T>& to, int lane, const StepLanes<double>& from) {
  for (int i = 0; i < 12; ++i) SetLane(to.x[i], lane, from.x[i]);
  for (int i = 0; i < 4; ++i) SetLane(to.w[i], lane, from.w[i]), SetLane(to.u[i], lane, from.u[i]);
  for (int i = 0; i < 3; ++i) SetLane(to.f[i], lane, from.f[i]);
}

namespace vehicle_internal {

template <typename T>
struct Three {
  T x, y, z;
};

// What the rotors do, held over a step: the residual rotor speed g(u), the thrust per mass a and
// the torques per inertia τ.
template <typename T>
struct Forcing {
  T g_u, a;
  Three<T> tau;
};
template <typename T>
[[gnu::always_inline]] inline Forcing<T> ForcingOf(const VehicleConstants<T>& c, const T (&w)[4], const T (&u)[4]) {
  return {w[0] - w[1] + w[2] - w[3], u[0] / c.mass_kg, {c.arm_x * u[1], c.arm_y * u[2], u[3] / c.inertia_z_kgm2}};
}

// Rows 10–12 of Eq. 4 (row 10 reads I_R/I_x; the paper prints I_R/I_R), signs as Eq. 2:
// ṗ = q r i1 − (I_R/I_x) q g(u) + τ_x,  q̇ = p r i2 + (I_R/I_y) p g(u) + τ_y,  ṙ = p q i3 + τ_z.
template <typename T>
[[gnu::always_inline]] inline Three<T> RatesDot(const VehicleConstants<T>& c, T g_u, const Three<T>& tau, const Three<T>& r) {
  return {r.y * r.z * c.i1 - c.gyro_x * r.y * g_u + tau.x,  //
          r.x * r.z * c.i2 + c.gyro_y * r.x * g_u + tau.y,  //
          r.x * r.y * c.i3 + tau.z};
}

// Rows 4–6: thrust a along the body z axis, gravity, the external force per mass f, at the
// attitude whose sines and cosines are s and co (roll, pitch, yaw).
template <typename T>
[[gnu::always_inline]] inline Three<T> Accel(const VehicleConstants<T>& c, T a, const Three<T>& f, const Three<T>& s,
                                             const Three<T>& co) {
  return {-(co.x * s.y * co.z + s.x * s.z) * a + f.x,  //
          -(co.x * s.y * s.z - s.x * co.z) * a + f.y,  //
          c.gravity_mps2 - co.x * co.y * a + f.z};
}

template <typename T>
[[gnu::always_inline]] inline Three<T> Axpy(const Three<T>& x, T h, const Three<T>& k) {
  return {x.x + h * k.x, x.y + h * k.y, x.z + h * k.z};
}

// The RK4 sum as Eigen evaluates x0 + (h/6)(k1 + 2 k2 + 2 k3 + k4).
template <typename T>
[[gnu::always_inline]] inline T Combine(T sixth, T x0, T k1, T k2, T k3, T k4) {
  return x0 + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// FastSinCos and SinCosOfSum for one angle per lane.
[[gnu::always_inline]] inline void SinCosOf(double x, double& s, double& c) {
  const SinCos r = FastSinCos(x);
  s = r.sin, c = r.cos;
}
template <typename V>
[[gnu::always_inline]] inline void SinCosOf(V x, V& s, V& c) {
  FastSinCosLanes(x, s, c);
}
[[gnu::always_inline]] inline void SinCosOfSumOf(double a_sin, double a_cos, double a, double d, double& s, double& c) {
  const SinCos r = SinCosOfSum({a_sin, a_cos}, a, d);
  s = r.sin, c = r.cos;
}
template <typename V>
[[gnu::always_inline]] inline void SinCosOfSumOf(V a_sin, V a_cos, V a, V d, V& s, V& c) {
  SinCosOfSumLanes(a_sin, a_cos, a, d, s, c);
}

// The sines and cosines of one Euler angle at the four RK4 stages: the angle's own, then the
// angle plus each increment by angle addition.
template <typename T>
[[gnu::always_inline]] inline void StageSinCos(T angle, T d1, T d2, T d3, T (&s)[4], T (&c)[4]) {
  SinCosOf(angle, s[0], c[0]);
  SinCosOfSumOf(s[0], c[0], angle, d1, s[1], c[1]);
  SinCosOfSumOf(s[0], c[0], angle, d2, s[2], c[2]);
  SinCosOfSumOf(s[0], c[0], angle, d3, s[3], c[3]);
}

// StageSinCos of roll, pitch and yaw. For one vehicle the three angles share the lanes of a
// vector instead (four with AVX; roll and pitch in two, yaw alone, without): the lane forms
// give each angle the bits of the scalar calls (tests/engine/trig_test.cc), in about the time
// of one.
template <typename T>
[[gnu::always_inline]] inline void StageSinCos3(const Three<T>& angle, const Three<T>& d1, const Three<T>& d2, const Three<T>& d3,
                                                T (&sr)[4], T (&cr)[4], T (&sp)[4], T (&cp)[4], T (&sy)[4], T (&cy)[4]) {
  if constexpr (std::is_same_v<T, double>) {
#if defined(__AVX__)
    using V = Double4;
    const V a = {angle.x, angle.y, angle.z, 0.0};
    V s[4], c[4];
    FastSinCosLanes(a, s[0], c[0]);
    SinCosOfSumLanes(s[0], c[0], a, V{d1.x, d1.y, d1.z, 0.0}, s[1], c[1]);
    SinCosOfSumLanes(s[0], c[0], a, V{d2.x, d2.y, d2.z, 0.0}, s[2], c[2]);
    SinCosOfSumLanes(s[0], c[0], a, V{d3.x, d3.y, d3.z, 0.0}, s[3], c[3]);
    for (int k = 0; k < 4; ++k) {
      sr[k] = s[k][0], cr[k] = c[k][0], sp[k] = s[k][1], cp[k] = c[k][1], sy[k] = s[k][2], cy[k] = c[k][2];
    }
#else
    using V = Double2;
    const V a = {angle.x, angle.y};
    V s[4], c[4];
    FastSinCosLanes(a, s[0], c[0]);
    SinCosOfSumLanes(s[0], c[0], a, V{d1.x, d1.y}, s[1], c[1]);
    SinCosOfSumLanes(s[0], c[0], a, V{d2.x, d2.y}, s[2], c[2]);
    SinCosOfSumLanes(s[0], c[0], a, V{d3.x, d3.y}, s[3], c[3]);
    for (int k = 0; k < 4; ++k) sr[k] = s[k][0], cr[k] = c[k][0], sp[k] = s[k][1], cp[k] = c[k][1];
    StageSinCos(angle.z, d1.z, d2.z, d3.z, sy, cy);
#endif
  } else {
    StageSinCos(angle.x, d1.x, d2.x, d3.x, sr, cr);
    StageSinCos(angle.y, d1.y, d2.y, d3.y, sp, cp);
    StageSinCos(angle.z, d1.z, d2.z, d3.z, sy, cy);
  }
}

}  // namespace vehicle_internal

/// Eq. 4 at one state, with the attitude's sines and cosines given: the derivative the RK4 step
/// below takes at each of its stages, for Derivative() (libm's trigonometry).
template <typename T>
[[gnu::always_inline]] inline void DerivativeLanes(const VehicleConstants<T>& c, const T (&x)[12], const T (&w)[4],
                                                   const T (&u)[4], const T (&f)[3], const T (&sin)[3], const T (&cos)[3],
                                                   T (&dx)[12]) {
  using vehicle_internal::Three;
  const vehicle_internal::Forcing<T> drive = vehicle_internal::ForcingOf(c, w, u);
  const T g_u = drive.g_u, a = drive.a;
  const Three<T> tau = drive.tau;
  const Three<T> rd = vehicle_internal::RatesDot(c, g_u, tau, {x[9], x[10], x[11]});
  const Three<T> acc = vehicle_internal::Accel(c, a, {f[0], f[1], f[2]}, {sin[0], sin[1], sin[2]}, {cos[0], cos[1], cos[2]});
  dx[0] = x[3], dx[1] = x[4], dx[2] = x[5];
  dx[3] = acc.x, dx[4] = acc.y, dx[5] = acc.z;
  dx[6] = x[9], dx[7] = x[10], dx[8] = x[11];
  dx[9] = rd.x, dx[10] = rd.y, dx[11] = rd.z;
}

/// One classical RK4 step of length dt_s on Eq. 4, rotor speeds held: s.next from s.x.
/// The body rates' derivatives do not involve the attitude, so the rates of all four stages come
/// first; they fix every stage's Euler angles, whose sines and cosines are then independent of
/// one another (the first from FastSinCos, the others from it by angle addition, SinCosOfSum,
/// both within rounding of libm); the translational rows come last. Nothing else is
/// approximated, and no expression differs from DerivativeLanes'.
template <typename T>
[[gnu::always_inline]] inline void Rk4Lanes(const VehicleConstants<T>& c, StepLanes<T>& s, T dt_s) {
  using vehicle_internal::Three;
  const vehicle_internal::Forcing<T> drive = vehicle_internal::ForcingOf(c, s.w, s.u);
  const T g_u = drive.g_u, a = drive.a;
  const Three<T> tau = drive.tau;
  const T half = 0.5 * dt_s;

  const Three<T> w0 = {s.x[9], s.x[10], s.x[11]};
  const Three<T> wd0 = vehicle_internal::RatesDot(c, g_u, tau, w0);
  const Three<T> w1 = vehicle_internal::Axpy(w0, half, wd0), wd1 = vehicle_internal::RatesDot(c, g_u, tau, w1);
  const Three<T> w2 = vehicle_internal::Axpy(w0, half, wd1), wd2 = vehicle_internal::RatesDot(c, g_u, tau, w2);
  const Three<T> w3 = vehicle_internal::Axpy(w0, dt_s, wd2), wd3 = vehicle_internal::RatesDot(c, g_u, tau, w3);

  // The attitude at each stage, angle + h · (the previous stage's rate), as sines and cosines:
  // [k] is stage k + 1's.
  T sr[4], cr[4], sp[4], cp[4], sy[4], cy[4];
  vehicle_internal::StageSinCos3({s.x[6], s.x[7], s.x[8]}, {half * w0.x, half * w0.y, half * w0.z},
                                 {half * w1.x, half * w1.y, half * w1.z}, {dt_s * w2.x, dt_s * w2.y, dt_s * w2.z}, sr, cr, sp, cp,
                                 sy, cy);
  const auto accel = [&](int k) {
    return vehicle_internal::Accel(c, a, {s.f[0], s.f[1], s.f[2]}, {sr[k], sp[k], sy[k]}, {cr[k], cp[k], cy[k]});
  };
  const Three<T> a0 = accel(0), a1 = accel(1), a2 = accel(2), a3 = accel(3);
  const Three<T> v0 = {s.x[3], s.x[4], s.x[5]};
  const Three<T> v1 = vehicle_internal::Axpy(v0, half, a0), v2 = vehicle_internal::Axpy(v0, half, a1);
  const Three<T> v3 = vehicle_internal::Axpy(v0, dt_s, a2);

  const T sixth = dt_s / 6.0;
  using vehicle_internal::Combine;
  s.next[0] = Combine(sixth, s.x[0], v0.x, v1.x, v2.x, v3.x);
  s.next[1] = Combine(sixth, s.x[1], v0.y, v1.y, v2.y, v3.y);
  s.next[2] = Combine(sixth, s.x[2], v0.z, v1.z, v2.z, v3.z);
  s.next[3] = Combine(sixth, v0.x, a0.x, a1.x, a2.x, a3.x);
  s.next[4] = Combine(sixth, v0.y, a0.y, a1.y, a2.y, a3.y);
  s.next[5] = Combine(sixth, v0.z, a0.z, a1.z, a2.z, a3.z);
  s.next[6] = Combine(sixth, s.x[6], w0.x, w1.x, w2.x, w3.x);
  s.next[7] = Combine(sixth, s.x[7], w0.y, w1.y, w2.y, w3.y);
  s.next[8] = Combine(sixth, s.x[8], w0.z, w1.z, w2.z, w3.z);
  s.next[9] = Combine(sixth, w0.x, wd0.x, wd1.x, wd2.x, wd3.x);
  s.next[10] = Combine(sixth, w0.y, wd0.y, wd1.y, wd2.y, wd3.y);
  s.next[11] = Combine(sixth, w0.z, wd0.z, wd1.z, wd2.z, wd3.z);
}

}  // namespace saa::engine
