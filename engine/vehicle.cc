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

namespace {

struct Vec3 {
  double x, y, z;
};

inline Vec3 Axpy(const Vec3& v, double h, const Vec3& k) { return {v.x + h * k.x, v.y + h * k.y, v.z + h * k.z}; }

// x0 + dt/6 (k1 + 2 k2 + 2 k3 + k4), as Eigen evaluates the textbook expression.
inline double Combine(double x0, double sixth, double k1, double k2, double k3, double k4) {
  return x0 + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace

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

  // Rows 7–12: the Euler angles' derivatives are the rates; the rates' depend on rates only.
  const auto rates_dot = [&](const Vec3& r) -> Vec3 {
    return {r.y * r.z * i1_ - gyro_x_ * r.y * g_u + torque_x,  //
            r.x * r.z * i2_ + gyro_y_ * r.x * g_u + torque_y,  //
            r.x * r.y * i3_ + torque_z};
  };
  const Vec3 r0{x[kRollRate], x[kPitchRate], x[kYawRate]};
  const Vec3 rd0 = rates_dot(r0);
  const Vec3 r1 = Axpy(r0, half, rd0), rd1 = rates_dot(r1);
  const Vec3 r2 = Axpy(r0, half, rd1), rd2 = rates_dot(r2);
  const Vec3 r3 = Axpy(r0, dt_s, rd2), rd3 = rates_dot(r3);

  // The attitude at each stage, angle + h · (the previous stage's rate), as sines and cosines.
  // Two lanes at a time: roll with pitch at each stage, yaw's first two stages together.
  const double roll = x[kRoll], pitch = x[kPitch], yaw = x[kYaw];
  SinCos sr0, sp0, sr1, sp1, sr2, sp2, sr3, sp3, sy1, sy2;
  FastSinCos2(roll, pitch, sr0, sp0);
  const SinCos sy0 = FastSinCos(yaw);
  SinCosOfSum2(sr0, roll, half * r0.x, sp0, pitch, half * r0.y, sr1, sp1);
  SinCosOfSum2(sr0, roll, half * r1.x, sp0, pitch, half * r1.y, sr2, sp2);
  SinCosOfSum2(sr0, roll, dt_s * r2.x, sp0, pitch, dt_s * r2.y, sr3, sp3);
  SinCosOfSum2(sy0, yaw, half * r0.z, sy0, yaw, half * r1.z, sy1, sy2);
  const SinCos sy3 = SinCosOfSum(sy0, yaw, dt_s * r2.z);

  // Rows 4–6: thrust along the body z axis, gravity, the external force.
  const auto accel = [&](const SinCos& r, const SinCos& p, const SinCos& y) -> Vec3 {
    return {-(r.cos * p.sin * y.cos + r.sin * y.sin) * a + fx,  //
            -(r.cos * p.sin * y.sin - r.sin * y.cos) * a + fy,  //
            g - r.cos * p.cos * a + fz};
  };
  const Vec3 v0{x[kVx], x[kVy], x[kVz]};
  const Vec3 a0 = accel(sr0, sp0, sy0), a1 = accel(sr1, sp1, sy1), a2 = accel(sr2, sp2, sy2), a3 = accel(sr3, sp3, sy3);
  // Rows 1–3: the stages' velocities.
  const Vec3 v1 = Axpy(v0, half, a0), v2 = Axpy(v0, half, a1), v3 = Axpy(v0, dt_s, a2);

  const double sixth = dt_s / 6.0;
  StateVector next;
  next[kX] = Combine(x[kX], sixth, v0.x, v1.x, v2.x, v3.x);
  next[kY] = Combine(x[kY], sixth, v0.y, v1.y, v2.y, v3.y);
  next[kZ] = Combine(x[kZ], sixth, v0.z, v1.z, v2.z, v3.z);
  next[kVx] = Combine(v0.x, sixth, a0.x, a1.x, a2.x, a3.x);
  next[kVy] = Combine(v0.y, sixth, a0.y, a1.y, a2.y, a3.y);
  next[kVz] = Combine(v0.z, sixth, a0.z, a1.z, a2.z, a3.z);
  next[kRoll] = Combine(roll, sixth, r0.x, r1.x, r2.x, r3.x);
  next[kPitch] = Combine(pitch, sixth, r0.y, r1.y, r2.y, r3.y);
  next[kYaw] = Combine(yaw, sixth, r0.z, r1.z, r2.z, r3.z);
  next[kRollRate] = Combine(r0.x, sixth, rd0.x, rd1.x, rd2.x, rd3.x);
  next[kPitchRate] = Combine(r0.y, sixth, rd0.y, rd1.y, rd2.y, rd3.y);
  next[kYawRate] = Combine(r0.z, sixth, rd0.z, rd1.z, rd2.z, rd3.z);
  return next;
}

StateVector Rk4Step(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w, double dt_s,
                    const Eigen::Vector3d& external_force_n) {
  return Dynamics(p).Step(x, w, dt_s, external_force_n);
}

}  // namespace saa::engine
