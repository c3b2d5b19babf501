#pragma once

// brake_and_turn: an avoider in the spirit of the rules of the air. When a threat is declared,
// stop closing on the most urgent one and turn right of it: the command is perpendicular to the
// threat's motion relative to the UAV, on the side that widens the miss (to the right in an
// exact head-on), plus a share straight away from it, at a fixed fraction of r_max.
//
// The whole contract an avoider keeps is in <engine/avoidance.h>: Command() is called at the
// evaluation rate while the supervisor is in AVOID, must return a finite velocity within
// r_max, must not throw, and must not depend on anything but its input and state that Reset()
// clears. This one keeps no state at all.

#include <cmath>
#include <string_view>

#include <avoiders/avoider.h>

namespace brake_and_turn {

/// The avoider's settings: its section of the config, /avoider/brake_and_turn.
struct Settings {
  double away_share = 0.5;   ///< weight of "straight away" against "sideways" (0: sideways only)
  double speed_ratio = 1.0;  ///< commanded speed as a fraction of r_max

  bool operator==(const Settings&) const = default;
};

class BrakeAndTurn final : public saa::avoiders::Avoider {
 public:
  explicit BrakeAndTurn(const Settings& s) : s_(s) {}

  std::string_view name() const override { return "brake_and_turn"; }

  saa::avoiders::AvoiderOutput Command(const saa::avoiders::AvoiderInput& in) override {
    saa::avoiders::AvoiderOutput out;
    out.velocity_mps = in.pilot_velocity_mps;
    // The most urgent threat: the earliest time to collision, then the smallest separation.
    const saa::engine::Threat* urgent = nullptr;
    for (const saa::engine::Threat& t : in.threats) {
      if (!urgent || t.engagement.ttc_s < urgent->engagement.ttc_s ||
          (t.engagement.ttc_s == urgent->engagement.ttc_s && t.engagement.rd_m < urgent->engagement.rd_m)) {
        urgent = &t;
      }
    }
    if (!urgent) return out;  // no threat: the pilot's command, unchanged
    // Unit vector from the threat to the UAV; an object exactly at the UAV's centre gives no
    // direction, so take the UAV's heading reversed (back off).
    Eigen::Vector2d away = in.uav_position_m - urgent->position_m;
    if (away.norm() < 1e-9) away = -Eigen::Vector2d(std::cos(in.uav_yaw_rad), std::sin(in.uav_yaw_rad));
    away.normalize();
    // Sideways: perpendicular to the threat's motion relative to the UAV, on the side the UAV
    // already passes. With no relative motion, or exactly head-on, turn right: in NED (x north,
    // y east), right of the line of sight d = −away is (−d_y, d_x) = (away_y, −away_x).
    const Eigen::Vector2d v_rel = in.uav_velocity_mps - urgent->velocity_mps;
    Eigen::Vector2d side = away;
    if (v_rel.norm() > 1e-6) side -= away.dot(v_rel.normalized()) * v_rel.normalized();
    side = side.norm() > 0.05 ? Eigen::Vector2d(side.normalized()) : Eigen::Vector2d(away.y(), -away.x());
    const Eigen::Vector2d direction = (side + s_.away_share * away).normalized();
    out.velocity_mps = s_.speed_ratio * in.r_max_mps * direction;
    out.evaluations = static_cast<int>(in.threats.size());
    return out;
  }

 private:
  Settings s_;
};

/// Reads /avoider/brake_and_turn: every key with its rule and one line of documentation (they
/// appear in `saa defaults --markdown --plugin …`); Finish() rejects any other key.
inline Settings Read(saa::avoiders::SettingsReader r) {
  Settings s;
  r.Number("away_share", s.away_share, saa::avoiders::Between(0.0, 10.0),
           "weight of moving straight away from the threat against moving sideways");
  // A Rule is {lo, hi, lo_open, hi_open}: here 0 < speed_ratio <= 1.
  r.Number("speed_ratio", s.speed_ratio, saa::avoiders::Rule{0.0, 1.0, true, false},
           "commanded speed as a fraction of r_max");
  r.Finish();
  return s;
}

/// The settings as the JSON Read() accepts: `saa defaults` prints Write(Read({})).
inline nlohmann::ordered_json Write(const Settings& s) {
  return {{"away_share", s.away_share}, {"speed_ratio", s.speed_ratio}};
}

}  // namespace brake_and_turn
