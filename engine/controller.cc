#include "engine/controller.h"

#include <algorithm>
#include <cmath>

#include "engine/angles.h"

namespace saa::engine {

std::string_view ToString(AttitudeFrame f) {
  return f == AttitudeFrame::kDesiredYaw ? "desired_yaw" : "actual_yaw";
}

AttitudeSetpoint VelocityController::Update(const StateVector& x, const VelocityCommand& cmd) {
  using namespace state;
  flags_ = {};
  const double g = p_.gravity_mps2;
  const double max_tilt = DegToRad(c_.max_tilt_deg);

  // Eq. 11: P on horizontal velocity, PD on altitude.
  Eigen::Vector2d accel(c_.k_vx * (cmd.velocity_mps.x() - x[kVx]), c_.k_vy * (cmd.velocity_mps.y() - x[kVy]));
  const double accel_vertical = c_.k_z * (cmd.z_m - x[kZ]) - c_.k_vz * x[kVz];
  // docs/model.md, "Controller": |ũ_1, ũ_2| ≤ g tan φ_max, direction kept.
  const double accel_max = g * tan_max_tilt_;
  if (const double n = accel.norm(); n > accel_max) {
    accel *= accel_max / n;
    flags_.accel_limited = true;
  }

  // Eq. 12, forward-facing flight; hold the yaw when the command gives no direction.
  if (cmd.velocity_mps.norm() > c_.yaw_hold_speed_mps) {
    const auto x_bits = std::bit_cast<std::uint64_t>(cmd.velocity_mps.x());
    const auto y_bits = std::bit_cast<std::uint64_t>(cmd.velocity_mps.y());
    if (x_bits != atan2_x_bits_ || y_bits != atan2_y_bits_) {
      atan2_x_bits_ = x_bits, atan2_y_bits_ = y_bits;
      atan2_ = std::atan2(cmd.velocity_mps.y(), cmd.velocity_mps.x());
    }
    held_yaw_rad_ = atan2_;
  }
  const double yaw_d = held_yaw_rad_;

  // Eq. 16 corrected (docs/model.md, "Controller"): u_1 = m (g − ũ_3), bounded so Eq. 17 never divides by ~0.
  double thrust = p_.mass_kg * (g - accel_vertical);
  const double weight = p_.mass_kg * g;
  const double thrust_clamped = std::clamp(thrust, c_.thrust_min_ratio * weight, c_.thrust_max_ratio * weight);
  if (thrust_clamped != thrust) flags_.thrust_limited = true;
  thrust = thrust_clamped;

  // Eq. 14: α, β from the desired yaw (paper) or from the yaw actually flown.
  const double frame_yaw = c_.attitude_frame == AttitudeFrame::kDesiredYaw ? yaw_d : x[kYaw];
  if (const auto bits = std::bit_cast<std::uint64_t>(frame_yaw); bits != frame_yaw_bits_) {
    frame_yaw_bits_ = bits, frame_cos_ = std::cos(frame_yaw), frame_sin_ = std::sin(frame_yaw);
  }
  const double alpha = frame_cos_, beta = frame_sin_;
  // Eq. 17: the 2×2 system has determinant (u_1/m)², so its inverse is explicit.
  const double a = thrust / p_.mass_kg;
  double roll_d = (-beta * accel.x() + alpha * accel.y()) / a;
  double pitch_d = (-alpha * accel.x() - beta * accel.y()) / a;
  if (std::abs(roll_d) > max_tilt || std::abs(pitch_d) > max_tilt) {
    roll_d = std::clamp(roll_d, -max_tilt, max_tilt);
    pitch_d = std::clamp(pitch_d, -max_tilt, max_tilt);
    flags_.tilt_limited = true;
  }
  return {roll_d, pitch_d, yaw_d, thrust};
}

AttitudeController::AttitudeController(const ControlConfig& c, const VehicleParams& p)
    : k_roll_(c.k_roll),
      k_pitch_(c.k_pitch),
      k_yaw_(c.k_yaw),
      w_roll_(c.w_roll),
      w_pitch_(c.w_pitch),
      w_yaw_(c.w_yaw),
      i1_((p.inertia_y_kgm2 - p.inertia_z_kgm2) / p.inertia_x_kgm2),
      i2_((p.inertia_z_kgm2 - p.inertia_x_kgm2) / p.inertia_y_kgm2),
      i3_((p.inertia_x_kgm2 - p.inertia_y_kgm2) / p.inertia_z_kgm2),
      roll_gain_(p.inertia_x_kgm2 / p.arm_length_m),
      pitch_gain_(p.inertia_y_kgm2 / p.arm_length_m),
      iz_(p.inertia_z_kgm2) {}

Inputs AttitudeController::Update(const StateVector& x, const AttitudeSetpoint& sp) const {
  using namespace state;
  const double pr = x[kRollRate], qr = x[kPitchRate], rr = x[kYawRate];
  // Eq. 8, then Eq. 7 with u*_j = w_j (x_jd − x_j).
  const double f2 = roll_gain_ * (k_roll_ * pr - qr * rr * i1_);
  const double f3 = pitch_gain_ * (k_pitch_ * qr - pr * rr * i2_);
  const double f4 = iz_ * (k_yaw_ * rr - pr * qr * i3_);
  return {sp.thrust_n,
          f2 + w_roll_ * (sp.roll_rad - x[kRoll]),
          f3 + w_pitch_ * (sp.pitch_rad - x[kPitch]),
          f4 + w_yaw_ * WrapAngle(sp.yaw_rad - x[kYaw])};
}

Inputs AttitudeControl(const ControlConfig& c, const VehicleParams& p, const StateVector& x,
                       const AttitudeSetpoint& sp) {
  return AttitudeController(c, p).Update(x, sp);
}

}  // namespace saa::engine
