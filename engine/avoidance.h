#pragma once

// The avoider contract, in engine so that the simulation loop can call an avoider without
// depending on the avoiders module (engine ← avoiders). Implementations and the registry live
// in avoiders/; avoiders/avoider.h is their public header.

#include <cstdint>
#include <limits>
#include <span>
#include <string_view>

#include <Eigen/Core>

#include "engine/evaluation.h"
#include "engine/lidar.h"
#include "engine/tracker.h"

namespace saa::engine {

/// One threatening track as the emergency evaluation saw it.
struct Threat {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
  Engagement engagement;
  int track_id = 0;
};

/// Everything an avoider may use (docs/model.md, "Avoiders").
struct AvoiderInput {
  double t_s = 0.0;
  Eigen::Vector2d uav_position_m = Eigen::Vector2d::Zero();
  Eigen::Vector2d uav_velocity_mps = Eigen::Vector2d::Zero();
  double uav_yaw_rad = 0.0;          ///< current yaw
  double yaw_at_onset_rad = 0.0;     ///< yaw when the current AVOID episode began
  double altitude_m = 0.0;           ///< current altitude above ground
  Eigen::Vector2d pilot_velocity_mps = Eigen::Vector2d::Zero();
  double r_max_mps = 1.5;            ///< maximum desirable speed
  double uav_radius_m = 1.5;         ///< γ4: R_d < 0 (a collision) when an object's periphery is closer
  std::span<const Threat> threats;   ///< the threats, at least one in AVOID
  std::span<const Track> tracks;     ///< every track, threatening or not
  /// The last LIDAR scan (its raw range returns, for range-based avoiders); nullptr if none.
  const LidarScan* scan = nullptr;
};

/// How a solve ended. Every avoider maps its solver's statuses onto these.
enum class SolveStatus {
  kOk,              ///< converged (or nothing to solve)
  kStopped,         ///< hit an evaluation or iteration limit; the best point found is used
  kFallback,        ///< the solver failed; the avoider's documented fallback command is used
};
std::string_view ToString(SolveStatus s);

struct AvoiderOutput {
  Eigen::Vector2d velocity_mps = Eigen::Vector2d::Zero();  ///< desired horizontal velocity
  /// Desired altitude above ground; NaN keeps the current altitude command.
  double altitude_m = std::numeric_limits<double>::quiet_NaN();
  SolveStatus status = SolveStatus::kOk;
  int evaluations = 0;  ///< objective evaluations (or solver iterations) spent
  /// False when no solver ran: the command comes from a plan held between replans. Such calls
  /// are not counted as solves, so solve times stay the solver's.
  bool solved = true;
};

/// How many solves ended in one raw solver status (e.g. Ipopt's "Solve_Succeeded").
struct SolverStatusCount {
  std::string_view status;
  std::int64_t count = 0;
};

/// `v` scaled down to at most `max_speed` (direction kept): how every avoider keeps ‖v‖ ≤ r_max.
inline Eigen::Vector2d ClipSpeed(const Eigen::Vector2d& v, double max_speed) {
  const double speed = v.norm();
  return speed > max_speed ? Eigen::Vector2d(v * (max_speed / speed)) : v;
}

/// A swappable avoidance strategy. Called at the evaluation rate while the supervisor is in
/// AVOID; each worker owns its own instance. Command() must not throw: solver failures are
/// mapped to SolveStatus::kFallback with a defined command.
class Avoider {
 public:
  virtual ~Avoider() = default;
  virtual std::string_view name() const = 0;
  /// Forgets state between encounters (warm starts, filters).
  virtual void Reset() {}
  virtual AvoiderOutput Command(const AvoiderInput& in) = 0;
  /// Every raw solver status seen since Reset(), with its count (empty: no solver to report).
  virtual std::span<const SolverStatusCount> solver_statuses() const { return {}; }
};

}  // namespace saa::engine
