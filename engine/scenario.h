#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace saa::engine {

/// The UAV at t = 0. Starts level, at rest in attitude, at `velocity_mps`.
struct UavInit {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  ///< x north, y east
  double altitude_m = 2.0;                               ///< above ground, > 0 (z = −altitude)
  Eigen::Vector2d velocity_mps{1.0, 0.0};
  /// Initial heading; absent: along the initial velocity, else along the pilot's first
  /// command, else north.
  std::optional<double> yaw_deg;

  bool operator==(const UavInit&) const = default;
};

/// One object: a vertical cylinder of infinite height (a circle in the x–y plane). It moves at
/// constant velocity unless it manoeuvres: a constant turn rate and a constant along-track
/// acceleration (its speed stops at zero). A static obstacle is an object at rest.
struct ObjectConfig {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();  ///< centre at t = 0
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();  ///< at t = 0
  double radius_m = 1.0;  ///< λ, > 0
  double turn_rate_deg_s = 0.0;      ///< positive turns right (like yaw)
  double acceleration_mps2 = 0.0;    ///< along the track
  std::string label{};               ///< what it is ("car", "static", …), for reports; no effect on the flight

  bool operator==(const ObjectConfig&) const = default;
};

enum class PilotModel {
  kConstant,  ///< one velocity command for the whole flight
  kSchedule,  ///< piecewise-constant commands switched at given times
};

/// One piece of a scheduled pilot: from `t_s` on, command `velocity_mps`.
struct PilotStep {
  double t_s = 0.0;
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();

  bool operator==(const PilotStep&) const = default;
};

/// The remote pilot: a horizontal velocity command; the altitude is held at the start altitude.
struct PilotConfig {
  PilotModel model = PilotModel::kConstant;
  Eigen::Vector2d velocity_mps{1.0, 0.0};  ///< kConstant
  std::vector<PilotStep> steps;            ///< kSchedule: sorted by t_s; before the first, at rest
  std::string label{};                     ///< what kind of pilot ("careless", …), for reports; no effect on the flight

  bool operator==(const PilotConfig&) const = default;
};

/// One encounter: the UAV, its pilot and the objects around it. Defaults: the paper's
/// Section VI scenario with its (x, y) numbers as printed.
struct ScenarioConfig {
  double duration_s = 30.0;
  UavInit uav;
  PilotConfig pilot;
  std::vector<ObjectConfig> objects = {
      {{30.0, -10.0}, {-3.0, 1.0}, 1.0},
      {{30.0, 30.0}, {-2.0, -1.0}, 2.0},
  };

  bool operator==(const ScenarioConfig&) const = default;
};

/// Safety zones around the UAV (Eq. 18–21), radii measured from the UAV's centre to an object's
/// periphery: Ω ≤ γ4 < A ≤ γ3 < C ≤ γ2 < D ≤ γ1. Paper values: γ3 = 10 + γ4, γ2 = 20 + γ4.
struct ZonesConfig {
  double gamma4_m = 1.5;   ///< anti-object zone Ω: also the collision radius (R_d < 0)
  double gamma3_m = 11.5;  ///< avoidance zone A
  double gamma2_m = 21.5;  ///< conflict zone C
  double gamma1_m = 30.0;  ///< detection zone D
  double ttc_threshold_s = 4.0;  ///< τ: an object in C is a threat when TTC < τ

  bool operator==(const ZonesConfig&) const = default;
};

}  // namespace saa::engine
