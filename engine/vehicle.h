#pragma once

#include <Eigen/Core>

#include "engine/vehicle_lanes.h"

namespace saa::engine {

/// Physical parameters of the quadrotor (paper Eq. 1–5). Defaults: the OS4 of Bouabdallah &
/// Siegwart, "Backstepping and Sliding-mode Techniques Applied to an Indoor Micro Quadrotor",
/// ICRA 2005 (docs/model.md, "Vehicle"). Rotor limits default to [0, 2 × hover speed], thrust/weight ≈ 4.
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

/// The 12-state vector of Eq. 4, NED inertial frame (docs/model.md, "Frames and state"):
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

/// Eq. 5: generalised inputs produced by the given rotor speeds, with thrust factor b and drag
/// factor d.
inline Inputs InputsFromRotorSpeeds(double b, double d, const RotorSpeeds& w) {
  const double s0 = w[0] * w[0], s1 = w[1] * w[1], s2 = w[2] * w[2], s3 = w[3] * w[3];
  return {b * (s0 + s1 + s2 + s3),  // u_1
          b * (s1 - s3),            // u_2
          b * (s0 - s2),            // u_3
          d * (s0 + s2 - s1 - s3)}; // u_4
}

/// Eq. 5 with the vehicle's factors.
inline Inputs InputsFromRotorSpeeds(const VehicleParams& p, const RotorSpeeds& w) {
  return InputsFromRotorSpeeds(p.thrust_factor_ns2, p.drag_factor_nms2, w);
}

/// Rotor speed at which the four rotors together carry the weight: √(m g / 4b).
double HoverRotorSpeed(const VehicleParams& p);

/// Eq. 4's constants of these parameters, for the lane-generic kernels (engine/vehicle_lanes.h).
VehicleConstants<double> ConstantsOf(const VehicleParams& p);

/// Eq. 4 with the gyroscopic terms (row 10 corrected: docs/model.md, "Vehicle"). Pure: no state, RNG, I/O or allocation.
/// `external_force_n` is an optional inertial-frame force (wind), zero by default.
StateVector Derivative(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w,
                       const Eigen::Vector3d& external_force_n = Eigen::Vector3d::Zero());

/// Eq. 4 integrated by classical fourth-order Runge–Kutta with the rotor speeds held over the
/// step: the vehicle model the simulation flies. Construct once per vehicle (it divides out the
/// parameters); Step() does not allocate.
class Dynamics {
 public:
  explicit Dynamics(const VehicleParams& p);

  /// One RK4 step of length dt_s: Rk4Lanes (engine/vehicle_lanes.h) for one vehicle, the
  /// textbook method on Derivative() but for the stages' attitude sines and cosines, which come
  /// from FastSinCos and SinCosOfSum and agree with libm to rounding.
  StateVector Step(const StateVector& x, const RotorSpeeds& w, double dt_s,
                   const Eigen::Vector3d& external_force_n = Eigen::Vector3d::Zero()) const;
  /// The same, with u = InputsFromRotorSpeeds(p, w) already at hand (the mixer's `applied`).
  StateVector Step(const StateVector& x, const RotorSpeeds& w, const Inputs& u, double dt_s,
                   const Eigen::Vector3d& external_force_n = Eigen::Vector3d::Zero()) const;
  /// Step()'s inputs laid out for Rk4Lanes with T = double: the state, the rotor speeds, the
  /// inputs and the force per mass (exactly 0 without a force, as Step() takes it).
  void Load(const StateVector& x, const RotorSpeeds& w, const Inputs& u, const Eigen::Vector3d& external_force_n,
            StepLanes<double>& s) const;
  const VehicleConstants<double>& constants() const { return c_; }

 private:
  VehicleParams p_;
  VehicleConstants<double> c_;
};

/// One classical fourth-order Runge–Kutta step of length dt_s with rotor speeds held constant
/// (Dynamics(p).Step(...)).
StateVector Rk4Step(const VehicleParams& p, const StateVector& x, const RotorSpeeds& w, double dt_s,
                    const Eigen::Vector3d& external_force_n = Eigen::Vector3d::Zero());

}  // namespace saa::engine
