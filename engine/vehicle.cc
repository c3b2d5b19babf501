#include "engine/vehicle.h"

#include <cmath>

namespace saa::engine {

double HoverRotorSpeed(const VehicleParams& p) {
  return std::sqrt(p.mass_kg * p.gravity_mps2 / (4.0 * p.thrust_factor_ns2));
}

VehicleConstants<double> ConstantsOf(const VehicleParams& p) {
  VehicleConstants<double> c;
  c.mass_kg = p.mass_kg, c.gravity_mps2 = p.gravity_mps2, c.inertia_z_kgm2 = p.inertia_z_kgm2;
  c.i1 = (p.inertia_y_kgm2 - p.inertia_z_kgm2) / p.inertia_x_kgm2;
  c.i2 = (p.inertia_z_kgm2 - p.inertia_x_kgm2) / p.inertia_y_kgm2;
  c.i3 = (p.inertia_x_kgm2 - p.inertia_y_kgm2) / p.inertia_z_kgm2;
  c.gyro_x = p.rotor_inertia_kgm2 / p.inertia_x_kgm2, c.gyro_y = p.rotor_inertia_kgm2 / p.inertia_y_kgm2;
  c.arm_x = p.arm_length_m / p.inertia_x_kgm2, c.arm_y = p.arm_length_m / p.inertia_y_kgm2;
  return c;
}

StateVector Derivative(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w,
                       const Eigen::Vector3d& external_force_n) {
  double xs[12], ws[4], us[4], f[3], sin[3], cos[3], dx[12];
  for (int i = 0; i < 12; ++i) xs[i] = x[i];
  const Inputs u = InputsFromRotorSpeeds(p, w);
  for (int i = 0; i < 4; ++i) ws[i] = w[i], us[i] = u[i];
  for (int i = 0; i < 3; ++i) {
    f[i] = external_force_n[i] / p.mass_kg;
    sin[i] = std::sin(x[state::kRoll + i]), cos[i] = std::cos(x[state::kRoll + i]);
  }
  DerivativeLanes(ConstantsOf(p), xs, ws, us, f, sin, cos, dx);
  return Eigen::Map<const StateVector>(dx);
}

Dynamics::Dynamics(const VehicleParams& p) : p_(p), c_(ConstantsOf(p)) {}

StateVector Dynamics::Step(const StateVector& x, const RotorSpeeds& w, double dt_s,
                           const Eigen::Vector3d& external_force_n) const {
  return Step(x, w, InputsFromRotorSpeeds(p_, w), dt_s, external_force_n);
}

void Dynamics::Load(const StateVector& x, const RotorSpeeds& w, const Inputs& u, const Eigen::Vector3d& external_force_n,
                    StepLanes<double>& s) const {
  for (int i = 0; i < 12; ++i) s.x[i] = x[i];
  for (int i = 0; i < 4; ++i) s.w[i] = w[i], s.u[i] = u[i];
  // 0 / m is 0: without a force, no three divisions per step.
  const bool force = !external_force_n.isZero();
  for (int i = 0; i < 3; ++i) s.f[i] = force ? external_force_n[i] / p_.mass_kg : 0.0;
}

StateVector Dynamics::Step(const StateVector& x, const RotorSpeeds& w, const Inputs& u, double dt_s,
                           const Eigen::Vector3d& external_force_n) const {
  StepLanes<double> s;
  Load(x, w, u, external_force_n, s);
  Rk4Lanes(c_, s, dt_s);
  return Eigen::Map<const StateVector>(s.next);
}

StateVector Rk4Step(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w, double dt_s,
                    const Eigen::Vector3d& external_force_n) {
  return Dynamics(p).Step(x, w, dt_s, external_force_n);
}

}  // namespace saa::engine
