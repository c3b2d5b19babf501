#pragma once

#include <vector>

#include "avoiders/avoider.h"
#include "engine/settings.h"

namespace saa::avoiders {

/// Settings of the autopilot-style velocity limiter. Names in brackets are the PX4 / ArduPilot
/// parameters each one models.
struct VelocityLimitConfig {
  /// kStop: PX4 Collision Prevention: the pilot's whole command is scaled down so that the
  /// vehicle can stop before the nearest return in every direction it has a component along.
  /// kSlide: ArduPilot simple avoidance: only the component towards each return is limited;
  /// the tangential part of the command is kept.
  enum class Behavior { kStop, kSlide } behavior = Behavior::kStop;
  double margin_m = 3.0;          ///< distance to keep from the sensor to a return [CP_DIST, AVOID_MARGIN]
  double delay_s = 0.4;           ///< reaction delay of sensing and control [CP_DELAY]
  double brake_decel_mps2 = 3.0;  ///< braking deceleration assumed [MPC_ACC_HOR, AVOID_ACCEL_MAX]
  double position_gain = 0.95;    ///< [1/s]: near the margin the limit is gain × distance left [MPC_XY_P]
  double bin_deg = 5.0;           ///< direction bins, centred on multiples of this (PX4's obstacle_distance: 5°)
  double guide_angle_deg = 30.0;  ///< stop: may turn the command this far towards freer bins [CP_GUIDE_ANG]
  bool move_without_data = false; ///< stop: allow commands into bins the sensor does not cover [CP_GO_NO_DATA]

  bool operator==(const VelocityLimitConfig&) const = default;
};

VelocityLimitConfig VelocityLimitFromJson(engine::settings::SettingsReader r);
nlohmann::ordered_json VelocityLimitToJson(const VelocityLimitConfig& c);

/// The approach of today's autopilots for piloted flight (PX4 Collision Prevention, ArduPilot
/// simple avoidance). It reads only the LIDAR's range returns, binned by world bearing into the
/// nearest return per bin, and ignores tracks and object velocities, as those systems do. In
/// each bin at distance d the speed allowed towards it is
///   s(d) = min(k x, −aτ + √((aτ)² + 2 a x)),  x = max(0, d − margin),
/// the speed from which, after the reaction delay τ, braking at a stops at the margin (and a
/// proportional limit k x near it). It therefore cannot avoid what it cannot see (the 90° blind
/// zone behind the UAV) nor an object that closes faster than the UAV retreats: a moving object
/// from behind is hit by design (tests pin this down). Memoryless; no allocation per call.
class VelocityLimitAvoider final : public Avoider {
 public:
  explicit VelocityLimitAvoider(const VelocityLimitConfig& c);
  std::string_view name() const override { return "velocity_limit"; }
  AvoiderOutput Command(const AvoiderInput& in) override;

  /// s(d): the speed allowed towards a return d_m away.
  double AllowedSpeed(double d_m) const;
  /// The nearest return per bin after the last Command(): the sensor's range where it saw nothing
  /// (free), NaN where it has no coverage. Bin b is centred on bearing b · bin_deg.
  const std::vector<double>& bins() const { return distance_; }

 private:
  int BinOf(double bearing_rad) const;
  void Bin(const AvoiderInput& in);
  Eigen::Vector2d Stop(const AvoiderInput& in) const;
  Eigen::Vector2d Slide(const AvoiderInput& in) const;

  VelocityLimitConfig c_;
  int bins_;
  double bin_rad_;
  std::vector<double> distance_;        // per bin, see bins()
  std::vector<Eigen::Vector2d> unit_;   // per bin: direction of its centre
};

}  // namespace saa::avoiders
