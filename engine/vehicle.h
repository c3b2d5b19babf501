#pragma once

#include <Eigen/Core>

namespace saa::engine {

/// Physical parameters of the quadrotor (paper Eq. 1–5). Defaults: the OS4 of Bouabdallah &
/// Siegwart, "Backstepping and Sliding-mode Techniques Applied to an Indoor Micro Quadrotor",
/// ICRA 2005 (SPEC §2). Rotor limits default to [0, 2 × hover speed], thrust/weight ≈ 4.
struct VehicleParams {
  double mass_kg = 0.65;
  double arm_length_m = 0.23;                ///< L, centre to rotor axis
  double inertia_x_kgm2 = 7.5e-3;            ///< I_x
  double inertia_y_kgm2 = 7.5e-3;            ///< I_y
  double inertia_z_kgm2 = 1.3e-2;            ///< I_z
  double rotor_inertia_kgm2 = 6e-5;          ///< I_R
  double thrust_factor_ns2 = 3.13e-5;        ///< b: thrust = b ω²
  double drag_factor_nms2 = 7.5e-7;          ///< d: reaction torque = d ω²
  double rotor_speed_min_radps = 0.0;        ///< ω_min
  double rotor_speed_max_radps = 451.4;      ///< ω_max (2 × hover for the defaults)
  double gravity_mps2 = 9.81;

  bool operator==(const VehicleParams&) const = default;
};

/// The 12-state vector of Eq. 4, NED inertial frame (SPEC §1):
/// 0–2 position (x, y, z) [m], 3–5 velocity [m/s], 6–8 Euler angles (φ, θ, ψ) [rad],
/// 9–11 body rates (≈ Euler rates, Eq. 3) [rad/s]. ψ is integrated, not wrapped.
using StateVector = Eigen::Matrix<double, 12, 1>;
/// Rotor speeds ω_1..ω_4 [rad/s]: 1 front, 2 and 4 the sides, 3 rear (Eq. 5).
using RotorSpeeds = Eigen::Vector4d;
/// Generalised inputs u = (u_1 thrust [N], u_2, u_3 [N] (times L gives torque), u_4 [N m]) of Eq. 5.
using Inputs = Eigen::Vector4d;

namespace state {
inline constexpr int kX = 0, kY = 1, kZ = 2, kVx = 3, kVy = 4, kVz = 5;
inline constexpr int kRoll = 6, kPitch = 7, kYaw = 8, kRollRate = 9, kPitchRate = 10, kYawRate = 11;
}  // namespace state

/// Eq. 5: generalised inputs produced by the given rotor speeds.
Inputs InputsFromRotorSpeeds(const VehicleParams& p, const RotorSpeeds& w);

/// Rotor speed at which the four rotors together carry the weight: √(m g / 4b).
double HoverRotorSpeed(const VehicleParams& p);

/// Eq. 4 with the gyroscopic terms (SPEC §2 corrections). Pure: no state, RNG, I/O or allocation.
/// `external_force_n` is an optional inertial-frame force (wind), zero by default.
StateVector Derivative(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w,
                       const Eigen::Vector3d& external_force_n = Eigen::Vector3d::Zero());

/// One classical fourth-order Runge–Kutta step of length dt_s with rotor speeds held constant.
StateVector Rk4Step(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w, double dt_s,
                    const Eigen::Vector3d& external_force_n = Eigen::Vector3d::Zero());

}  // namespace saa::engine
