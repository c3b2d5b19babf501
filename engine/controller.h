#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <string_view>

#include "engine/angles.h"
#include "engine/vehicle.h"

namespace saa::engine {

/// Which yaw Eq. 14 takes α = cos ψ, β = sin ψ from (docs/model.md, "Controller").
enum class AttitudeFrame {
  kDesiredYaw,  ///< x_9d, as the paper: speed overshoots while the yaw lags in turns
  kActualYaw,   ///< x_9: the tilt is applied in the direction the vehicle really faces
};
std::string_view ToString(AttitudeFrame f);

/// Gains, limits and loop rates of the vehicle controller (paper Section IV; docs/model.md, "Controller").
///
/// Closed loops of the defaults, with the OS4 parameters:
///  roll/pitch  φ̈ = K φ̇ + (L w / I_x)(φ_d − φ): s² + 80 s + 1600, double pole at −40 rad/s;
///  yaw         ψ̈ = K_4 ψ̇ + (w_4 / I_z) e_ψ:   s² + 20 s + 100,  double pole at −10 rad/s;
///  horizontal  v̇ = k_v (v_d − v):              pole at −5 rad/s (τ = 0.2 s) outside the limits;
///  altitude    z̈ = k_z (z_d − z) − k_vz ż:     s² + 6 s + 9,     double pole at −3 rad/s.
/// w = (K/2)² I/L puts the attitude poles together; change w with the vehicle's inertia.
struct ControlConfig {
  double attitude_rate_hz = 1000.0;  ///< attitude loop; must divide the dynamics rate
  double velocity_rate_hz = 200.0;   ///< velocity loop; must divide the dynamics rate
  AttitudeFrame attitude_frame = AttitudeFrame::kDesiredYaw;
  double k_roll = -80.0;             ///< K_2 [1/s], < 0
  double k_pitch = -80.0;            ///< K_3 [1/s], < 0
  double k_yaw = -20.0;              ///< K_4 [1/s], < 0; softer: yaw torque saturates near 0.15 N m
  double w_roll = 1600.0 * 7.5e-3 / 0.23;   ///< w_2 [N/rad]
  double w_pitch = 1600.0 * 7.5e-3 / 0.23;  ///< w_3 [N/rad]
  double w_yaw = 100.0 * 1.3e-2;            ///< w_4 [N m/rad]
  double k_vx = 5.0;                 ///< k_1 [1/s]
  double k_vy = 5.0;                 ///< k_2 [1/s]
  double k_z = 9.0;                  ///< k_3 [1/s²]
  double k_vz = 6.0;                 ///< k_4 [1/s]
  double max_tilt_deg = 25.0;        ///< φ_max: bounds φ_d, θ_d and |ũ_1, ũ_2| ≤ g tan φ_max
  double thrust_min_ratio = 0.5;     ///< u_1 ≥ ratio · m g
  double thrust_max_ratio = 1.6;     ///< u_1 ≤ ratio · m g
  double yaw_hold_speed_mps = 0.05;  ///< below this commanded speed the desired yaw is held

  bool operator==(const ControlConfig&) const = default;
};

/// What the velocity loop asks of the attitude loop.
struct AttitudeSetpoint {
  double roll_rad = 0.0;   ///< x_7d
  double pitch_rad = 0.0;  ///< x_8d
  double yaw_rad = 0.0;    ///< x_9d (wrapped)
  double thrust_n = 0.0;   ///< u_1
};

/// The pilot's (or avoider's) command to the vehicle controller.
struct VelocityCommand {
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();  ///< v_xd, v_yd (inertial)
  double z_m = 0.0;                                        ///< z_d (NED: negative above ground)
};

/// Which limits were active at the last velocity-loop update.
struct VelocityLoopFlags {
  bool accel_limited = false;
  bool tilt_limited = false;
  bool thrust_limited = false;
};

/// Outer velocity loop (Eq. 9–17, with Eq. 16 corrected and the limits of docs/model.md, "Controller").
/// Holds one piece of state: the last desired yaw, kept while the commanded speed is small.
class VelocityController {
 public:
  VelocityController(const ControlConfig& c, const VehicleParams& p)
      : c_(c), p_(p), tan_max_tilt_(std::tan(DegToRad(c.max_tilt_deg))) {}
  /// Starts holding `yaw_rad` until a command with speed above the hold threshold arrives.
  void Reset(double yaw_rad) { held_yaw_rad_ = yaw_rad; }
  AttitudeSetpoint Update(const StateVector& x, const VelocityCommand& cmd);
  const VelocityLoopFlags& flags() const { return flags_; }

 private:
  ControlConfig c_;
  VehicleParams p_;
  double tan_max_tilt_;  // tan φ_max, for the horizontal acceleration limit
  double held_yaw_rad_ = 0.0;
  VelocityLoopFlags flags_;
  // The loop's two libm calls, memoised on their arguments' bits: a pilot's or an avoider's
  // command stays the same for many 5 ms updates, and so, in the desired-yaw frame, does the
  // frame's yaw. Each pair is consistent from the start (atan2(0, 1) = 0, cos 0 = 1, sin 0 = 0).
  std::uint64_t atan2_x_bits_ = std::bit_cast<std::uint64_t>(1.0), atan2_y_bits_ = 0;
  double atan2_ = 0.0;
  std::uint64_t frame_yaw_bits_ = 0;
  double frame_cos_ = 1.0, frame_sin_ = 0.0;
};

/// Inner attitude loop: feedback linearisation Eq. 7–8 with u*_j = w_j (desired − actual);
/// the yaw error is wrapped to (−π, π]. Update() returns the demanded u; the mixer saturates it.
/// Construct once per vehicle: it divides out the inertia ratios the loop uses every step.
class AttitudeController {
 public:
  AttitudeController(const ControlConfig& c, const VehicleParams& p);
  Inputs Update(const StateVector& x, const AttitudeSetpoint& sp) const;

 private:
  double k_roll_, k_pitch_, k_yaw_, w_roll_, w_pitch_, w_yaw_;
  double i1_, i2_, i3_;            // (I_y − I_z)/I_x, (I_z − I_x)/I_y, (I_x − I_y)/I_z
  double roll_gain_, pitch_gain_;  // I_x / L, I_y / L
  double iz_;
};

/// AttitudeController(c, p).Update(x, sp).
Inputs AttitudeControl(const ControlConfig& c, const VehicleParams& p, const StateVector& x,
                       const AttitudeSetpoint& sp);

}  // namespace saa::engine
