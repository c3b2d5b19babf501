#include "engine/vehicle.h"

#include <cmath>

namespace saa::engine {

Inputs InputsFromRotorSpeeds(const VehicleParams& p, const RotorSpeeds& w) {
  const Eigen::Vector4d s = w.cwiseAbs2();
  const double b = p.thrust_factor_ns2;
  return {b * (s[0] + s[1] + s[2] + s[3]),                    // Eq. 5, u_1
          b * (s[1] - s[3]),                                  // u_2
          b * (s[0] - s[2]),                                  // u_3
          p.drag_factor_nms2 * (s[0] + s[2] - s[1] - s[3])};  // u_4
}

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

StateVector Rk4Step(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w, double dt_s,
                    const Eigen::Vector3d& external_force_n) {
  const StateVector k1 = Derivative(p, x, w, external_force_n);
  const StateVector k2 = Derivative(p, x + 0.5 * dt_s * k1, w, external_force_n);
  const StateVector k3 = Derivative(p, x + 0.5 * dt_s * k2, w, external_force_n);
  const StateVector k4 = Derivative(p, x + dt_s * k3, w, external_force_n);
  return x + (dt_s / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace saa::engine
