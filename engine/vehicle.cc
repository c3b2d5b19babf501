#include "engine/vehicle.h"

#include <cmath>

#include "engine/angles.h"
#include "engine/trig.h"

namespace saa::engine {

double HoverRotorSpeed(const VehicleParams& p) {
  return std::sqrt(p.mass_kg * p.gravity_mps2 / (4.0 * p.thrust_factor_ns2));
}

StateVector Derivative(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w,
                       const Eigen::Vector3d& external_force_n) {
  using namespace state;
  const Inputs u = InputsFromRotorSpeeds(p, w);
  const double g_u = w[0] - w[1] + w[2] - w[3];  // residual rotor speed g(u)
  const double cr = std::cos(x[kRoll]), sr = std::sin(x[kRoll]);
  const double cp = std::cos(x[kPitch]), sp = std::sin(x[kPitch]);
  const double cy = std::cos(x[kYaw]), sy = std::sin(x[kYaw]);
  const double a = u[0] / p.mass_kg;
  const double ix = p.inertia_x_kgm2, iy = p.inertia_y_kgm2, iz = p.inertia_z_kgm2;
  const double i1 = (iy - iz) / ix, i2 = (iz - ix) / iy, i3 = (ix - iy) / iz;
  const double pr = x[kRollRate], qr = x[kPitchRate], rr = x[kYawRate];

  StateVector dx;
  dx[kX] = x[kVx];
  dx[kY] = x[kVy];
  dx[kZ] = x[kVz];
  dx[kVx] = -(cr * sp * cy + sr * sy) * a + external_force_n[0] / p.mass_kg;
  dx[kVy] = -(cr * sp * sy - sr * cy) * a + external_force_n[1] / p.mass_kg;
  dx[kVz] = p.gravity_mps2 - cr * cp * a + external_force_n[2] / p.mass_kg;
  dx[kRoll] = pr;
  dx[kPitch] = qr;
  dx[kYaw] = rr;
  // Rows 10–12 of Eq. 4; row 10 reads I_R/I_x (the paper prints I_R/I_R), signs as Eq. 2.
  dx[kRollRate] = qr * rr * i1 - (p.rotor_inertia_kgm2 / ix) * qr * g_u + (p.arm_length_m / ix) * u[1];
  dx[kPitchRate] = pr * rr * i2 + (p.rotor_inertia_kgm2 / iy) * pr * g_u + (p.arm_length_m / iy) * u[2];
  dx[kYawRate] = pr * qr * i3 + u[3] / iz;
  return dx;
}

Dynamics::Dynamics(const VehicleParams& p)
    : p_(p),
      i1_((p.inertia_y_kgm2 - p.inertia_z_kgm2) / p.inertia_x_kgm2),
      i2_((p.inertia_z_kgm2 - p.inertia_x_kgm2) / p.inertia_y_kgm2),
      i3_((p.inertia_x_kgm2 - p.inertia_y_kgm2) / p.inertia_z_kgm2),
      gyro_x_(p.rotor_inertia_kgm2 / p.inertia_x_kgm2),
      gyro_y_(p.rotor_inertia_kgm2 / p.inertia_y_kgm2),
      arm_x_(p.arm_length_m / p.inertia_x_kgm2),
      arm_y_(p.arm_length_m / p.inertia_y_kgm2) {}

StateVector Dynamics::Step(const StateVector& x, const RotorSpeeds& w, double dt_s,
                           const Eigen::Vector3d& external_force_n) const {
  return Step(x, w, InputsFromRotorSpeeds(p_, w), dt_s, external_force_n);
}

StateVector Dynamics::Step(const StateVector& x, const RotorSpeeds& w, const Inputs& u, double dt_s,
                           const Eigen::Vector3d& external_force_n) const {
  // The same expressions, in the same order, as Derivative(), arranged by what they depend on.
  // The body rates' derivatives (rows 10–12) do not involve the attitude, so the rates of all
  // four stages come first; they fix every stage's Euler angles, whose sines and cosines are
  // then independent of one another; the translational rows come last. Written out stage by
  // stage so that it all stays in registers. Nothing is skipped or approximated except that
  // trigonometry, which agrees with libm to rounding.
  using namespace state;
  const double g_u = w[0] - w[1] + w[2] - w[3];
  const double a = u[0] / p_.mass_kg;
  const double torque_x = arm_x_ * u[1], torque_y = arm_y_ * u[2], torque_z = u[3] / p_.inertia_z_kgm2;
  double fx = 0.0, fy = 0.0, fz = 0.0;  // what 0 / m gives, without three divisions per step
  if (!external_force_n.isZero()) {
    fx = external_force_n[0] / p_.mass_kg, fy = external_force_n[1] / p_.mass_kg, fz = external_force_n[2] / p_.mass_kg;
  }
  const double half = 0.5 * dt_s, g = p_.gravity_mps2;

  StateVector next;
#if defined(__AVX__)
  // x, y and z (roll, pitch and yaw for the attitude) share the lanes of a Double4, the fourth
  // lane zero. Each lane does the scalar expression's operations in its order, so the result is
  // the same bits: x − y is computed as x + (−y), (−c)·y as −(c·y), both exact; a lane's extra
  // terms are exact zeros (0 · p g(u) in ṙ, 0 · s_y in v̇_z, and 0 in place of g in v̇_x, v̇_y),
  // which change a result only by the sign of a zero.
  using V = Double4;

  // Rows 7–12: the Euler angles' derivatives are the rates; the rates' depend on rates only.
  // ṗ = q r i1 − (J_r/I_x) q g(u) + τ_x,  q̇ = p r i2 + (J_r/I_y) p g(u) + τ_y,  ṙ = p q i3 + τ_z.
  const V inertia = {i1_, i2_, i3_, 0.0}, gyro = {-gyro_x_, gyro_y_, 0.0, 0.0}, torque = {torque_x, torque_y, torque_z, 0.0};
  const auto rates_dot = [&](V r) -> V {
    const V qpp = {r[1], r[0], r[0], 0.0}, rrq = {r[2], r[2], r[1], 0.0};
    return ((qpp * rrq) * inertia + (gyro * qpp) * g_u) + torque;
  };
  const V w0 = {x[kRollRate], x[kPitchRate], x[kYawRate], 0.0};
  const V wd0 = rates_dot(w0);
  const V w1 = w0 + half * wd0, wd1 = rates_dot(w1);
  const V w2 = w0 + half * wd1, wd2 = rates_dot(w2);
  const V w3 = w0 + dt_s * wd2, wd3 = rates_dot(w3);

  // The attitude at each stage, angle + h · (the previous stage's rate), as sines and cosines.
  const V att = {x[kRoll], x[kPitch], x[kYaw], 0.0};
  V sin0, cos0, sin1, cos1, sin2, cos2, sin3, cos3;
  FastSinCosLanes(att, sin0, cos0);
  SinCosOfSumLanes(sin0, cos0, att, half * w0, sin1, cos1);
  SinCosOfSumLanes(sin0, cos0, att, half * w1, sin2, cos2);
  SinCosOfSumLanes(sin0, cos0, att, dt_s * w2, sin3, cos3);

  // Rows 4–6: thrust along the body z axis, gravity, the external force.
  // v̇_x = −(c_r s_p c_y + s_r s_y) a + f_x,  v̇_y = −(c_r s_p s_y − s_r c_y) a + f_y,
  // v̇_z = g − c_r c_p a + f_z.
  const V gravity = {0.0, 0.0, g, 0.0}, f = {fx, fy, fz, 0.0};
  // The lanes are gathered by shuffles (one or two instructions each), not element by element.
  // Lane 2 of q is 0 · s_y = ±0, which leaves c_r c_p unchanged (never zero below 90° tilt).
  const V zero = {0.0, 0.0, 0.0, 0.0}, one_zero = {1.0, 0.0, 1.0, 0.0};
  const auto accel = [&](V s, V c) {
    const V cr = __builtin_shufflevector(c, c, 0, 0, 0, 0), sp_cp = __builtin_shufflevector(s, c, 1, 1, 5, 5);
    const V cy_sy = __builtin_shufflevector(c, s, 2, 6, 2, 6);
    const V p = (cr * sp_cp) * __builtin_shufflevector(cy_sy, one_zero, 0, 1, 4, 5);  // (c_r s_p c_y, c_r s_p s_y, c_r c_p)
    // (s_r s_y, −s_r c_y, 0)
    const V q = __builtin_shufflevector(s, zero, 0, 0, 4, 4) * __builtin_shufflevector(s, -c, 2, 6, 2, 6);
    return (gravity - (p + q) * a) + f;
  };
  const V a0 = accel(sin0, cos0), a1 = accel(sin1, cos1), a2 = accel(sin2, cos2), a3 = accel(sin3, cos3);
  // Rows 1–3: the stages' velocities.
  const V v0 = {x[kVx], x[kVy], x[kVz], 0.0};
  const V v1 = v0 + half * a0, v2 = v0 + half * a1, v3 = v0 + dt_s * a2;

  const double sixth = dt_s / 6.0;
  const auto combine = [sixth](V x0, V k1, V k2, V k3, V k4) {
    return x0 + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4);  // as Eigen evaluates the textbook sum
  };
  const V pos = combine(V{x[kX], x[kY], x[kZ], 0.0}, v0, v1, v2, v3), vel = combine(v0, a0, a1, a2, a3);
  const V angle = combine(att, w0, w1, w2, w3), rate = combine(w0, wd0, wd1, wd2, wd3);
  next[kX] = pos[0], next[kY] = pos[1], next[kZ] = pos[2];
  next[kVx] = vel[0], next[kVy] = vel[1], next[kVz] = vel[2];
  next[kRoll] = angle[0], next[kPitch] = angle[1], next[kYaw] = angle[2];
  next[kRollRate] = rate[0], next[kPitchRate] = rate[1], next[kYawRate] = rate[2];
#else
  // Without AVX a four-lane vector is emulated, element by element, and the step is much slower
  // (docs/performance.md, "Measurements behind the code"): there, the form below.
  // The x and y components (roll and pitch for the attitude) share the two lanes of a Double2,
  // z (yaw) stays scalar. Each lane does the scalar expression's operations in its order, so the
  // result is the same bits: x − y is computed as x + (−y), and (−c)·y as −(c·y), both exact.
  using V = Double2;
  const auto swap = [](V v) { return V{v[1], v[0]}; };

  // Rows 7–12: the Euler angles' derivatives are the rates; the rates' depend on rates only.
  // ṗ = q r i1 − (J_r/I_x) q g(u) + τ_x,  q̇ = p r i2 + (J_r/I_y) p g(u) + τ_y,  ṙ = p q i3 + τ_z.
  const V inertia_xy = {i1_, i2_}, gyro_xy = {-gyro_x_, gyro_y_}, torque_xy = {torque_x, torque_y};
  struct Rates {
    V xy;      // roll and pitch rates (or their derivatives)
    double z;  // yaw rate
  };
  const auto rates_dot = [&](const Rates& r) -> Rates {
    const V other = swap(r.xy);  // (q, p)
    return {((other * r.z) * inertia_xy + (gyro_xy * other) * g_u) + torque_xy, r.xy[0] * r.xy[1] * i3_ + torque_z};
  };
  const auto axpy = [](const Rates& r, double h, const Rates& k) -> Rates { return {r.xy + h * k.xy, r.z + h * k.z}; };
  const Rates w0{{x[kRollRate], x[kPitchRate]}, x[kYawRate]};
  const Rates wd0 = rates_dot(w0);
  const Rates w1 = axpy(w0, half, wd0), wd1 = rates_dot(w1);
  const Rates w2 = axpy(w0, half, wd1), wd2 = rates_dot(w2);
  const Rates w3 = axpy(w0, dt_s, wd2), wd3 = rates_dot(w3);

  // The attitude at each stage, angle + h · (the previous stage's rate), as sines and cosines:
  // roll and pitch in the two lanes, yaw's first two stages together, its last alone.
  const V att = {x[kRoll], x[kPitch]};
  const double yaw = x[kYaw];
  V sin0, cos0, sin1, cos1, sin2, cos2, sin3, cos3;
  FastSinCos2(att, sin0, cos0);
  SinCosOfSum2(sin0, cos0, att, half * w0.xy, sin1, cos1);
  SinCosOfSum2(sin0, cos0, att, half * w1.xy, sin2, cos2);
  SinCosOfSum2(sin0, cos0, att, dt_s * w2.xy, sin3, cos3);
  const SinCos sy0 = FastSinCos(yaw);
  V sin_y12, cos_y12;
  SinCosOfSum2(V{sy0.sin, sy0.sin}, V{sy0.cos, sy0.cos}, V{yaw, yaw}, V{half * w0.z, half * w1.z}, sin_y12, cos_y12);
  const SinCos sy3 = SinCosOfSum(sy0, yaw, dt_s * w2.z);

  // Rows 4–6: thrust along the body z axis, gravity, the external force.
  // v̇_x = −(c_r s_p c_y + s_r s_y) a + f_x,  v̇_y = −(c_r s_p s_y − s_r c_y) a + f_y,
  // v̇_z = g − c_r c_p a + f_z.
  const V f_xy = {fx, fy};
  const auto accel_xy = [&](V sin_rp, V cos_rp, double sin_y, double cos_y) {
    const V p = (cos_rp[0] * sin_rp[1]) * V{cos_y, sin_y}, q = sin_rp[0] * V{sin_y, -cos_y};
    return -(p + q) * a + f_xy;
  };
  const auto accel_z = [&](V cos_rp) { return g - cos_rp[0] * cos_rp[1] * a + fz; };
  const V a0 = accel_xy(sin0, cos0, sy0.sin, sy0.cos), a1 = accel_xy(sin1, cos1, sin_y12[0], cos_y12[0]);
  const V a2 = accel_xy(sin2, cos2, sin_y12[1], cos_y12[1]), a3 = accel_xy(sin3, cos3, sy3.sin, sy3.cos);
  const double a0z = accel_z(cos0), a1z = accel_z(cos1), a2z = accel_z(cos2), a3z = accel_z(cos3);
  // Rows 1–3: the stages' velocities.
  const V v0 = {x[kVx], x[kVy]};
  const double v0z = x[kVz];
  const V v1 = v0 + half * a0, v2 = v0 + half * a1, v3 = v0 + dt_s * a2;
  const double v1z = v0z + half * a0z, v2z = v0z + half * a1z, v3z = v0z + dt_s * a2z;

  const double sixth = dt_s / 6.0;
  const auto combine = [sixth](auto x0, auto k1, auto k2, auto k3, auto k4) {
    return x0 + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4);  // as Eigen evaluates the textbook sum
  };
  const V pos = combine(V{x[kX], x[kY]}, v0, v1, v2, v3), vel = combine(v0, a0, a1, a2, a3);
  const V angle = combine(att, w0.xy, w1.xy, w2.xy, w3.xy), rate = combine(w0.xy, wd0.xy, wd1.xy, wd2.xy, wd3.xy);
  next[kX] = pos[0], next[kY] = pos[1];
  next[kZ] = combine(x[kZ], v0z, v1z, v2z, v3z);
  next[kVx] = vel[0], next[kVy] = vel[1];
  next[kVz] = combine(v0z, a0z, a1z, a2z, a3z);
  next[kRoll] = angle[0], next[kPitch] = angle[1];
  next[kYaw] = combine(yaw, w0.z, w1.z, w2.z, w3.z);
  next[kRollRate] = rate[0], next[kPitchRate] = rate[1];
  next[kYawRate] = combine(w0.z, wd0.z, wd1.z, wd2.z, wd3.z);
#endif
  return next;
}

StateVector Rk4Step(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w, double dt_s,
                    const Eigen::Vector3d& external_force_n) {
  return Dynamics(p).Step(x, w, dt_s, external_force_n);
}

}  // namespace saa::engine
