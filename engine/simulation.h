#pragma once

#include <atomic>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "engine/avoidance.h"
#include "engine/config.h"
#include "engine/controller.h"
#include "engine/mixer.h"
#include "engine/perception.h"
#include "engine/supervisor.h"
#include "engine/vehicle.h"
#include "engine/world.h"

namespace saa::engine {

/// Why a run ended before its duration. A diverged run is an outcome, not a crash.
enum class Divergence {
  kNone,
  kNonFiniteState,   ///< NaN or infinity in the state
  kAttitudeLimit,    ///< |roll| or |pitch| beyond sim.max_attitude_deg: the vehicle tumbled
};
std::string_view ToString(Divergence d);

/// Ground-truth metrics of one object over a run.
struct ObjectMetrics {
  double min_rd_m = std::numeric_limits<double>::infinity();
  double t_min_rd_s = 0.0;
  double first_collision_s = std::numeric_limits<double>::quiet_NaN();  ///< NaN: never R_d < 0

  // Perception quality, sampled every perception cycle while the object is within LIDAR range
  // (horizontal distance to its periphery ≤ range_max_m), against its best confirmed track.
  std::int64_t in_range_cycles = 0;
  std::int64_t tracked_cycles = 0;  ///< in range and held by a confirmed track
  double position_se_sum_m2 = 0.0;
  double velocity_se_sum_m2ps2 = 0.0;
  double first_in_range_s = std::numeric_limits<double>::quiet_NaN();
  double first_confirmed_s = std::numeric_limits<double>::quiet_NaN();
  double first_threat_s = std::numeric_limits<double>::quiet_NaN();

  bool collided() const { return !std::isnan(first_collision_s); }
  double position_rmse_m() const;    ///< NaN if never tracked
  double velocity_rmse_mps() const;  ///< NaN if never tracked
};

/// A time-stamped change in the evaluation or the supervisor (docs/model.md, "Supervisor").
enum class EventType { kZone, kThreatOn, kThreatOff, kMode, kCollision };
std::string_view ToString(EventType t);

struct Event {
  double t_s = 0.0;
  EventType type = EventType::kMode;
  int object = 0;  ///< 1-based, config order; 0 for mode changes
  Zone zone = Zone::kOutside;  ///< kZone: the zone entered
  Mode mode = Mode::kPilot;    ///< kMode: the mode entered
};

/// What the supervisor and the avoider did over a run.
struct AvoidanceMetrics {
  double time_in_avoid_s = 0.0;
  double time_in_coast_s = 0.0;
  std::int64_t mode_changes = 0;
  std::int64_t interventions = 0;  ///< PILOT → AVOID transitions
  double first_trigger_s = std::numeric_limits<double>::quiet_NaN();
  double max_speed_in_avoid_mps = 0.0;  ///< overshoot = this − r_max (only meaningful if AVOID occurred)
  std::int64_t solves = 0;          ///< avoider calls that ran its solver
  std::int64_t held_commands = 0;   ///< avoider calls answered from a held plan (no solve)
  double solve_time_total_us = 0.0;
  double solve_time_max_us = 0.0;
  std::int64_t solver_stopped = 0;
  std::int64_t solver_fallbacks = 0;
  std::int64_t solver_evaluations = 0;
  std::int64_t events_dropped = 0;  ///< beyond the reserved event capacity (never in practice)
  /// The avoider's raw solver statuses seen (e.g. Ipopt's), with counts; filled when the run ends.
  std::vector<std::pair<std::string, std::int64_t>> solver_statuses;
};

/// How often each limit was active: velocity-loop updates resp. attitude-loop updates.
struct SaturationCounts {
  std::int64_t velocity_updates = 0;
  std::int64_t accel_limited = 0;
  std::int64_t tilt_limited = 0;
  std::int64_t thrust_limited = 0;
  std::int64_t attitude_updates = 0;
  std::int64_t mixer_yaw_reduced = 0;
  std::int64_t mixer_thrust_clipped = 0;
  std::int64_t mixer_roll_pitch_reduced = 0;
};

/// Ground-truth metrics of a run (always from ground truth, never from tracks: docs/model.md, "Collision").
struct RunMetrics {
  std::vector<ObjectMetrics> objects;
  double min_rd_m = std::numeric_limits<double>::infinity();
  double max_speed_mps = 0.0;  ///< max horizontal speed ‖v_xy‖
  double t_max_speed_s = 0.0;
  double max_tilt_rad = 0.0;   ///< max of |roll|, |pitch|
  double max_altitude_error_m = 0.0;
  SaturationCounts saturation;
  AvoidanceMetrics avoidance;
  std::vector<Event> events;
  Divergence divergence = Divergence::kNone;
  double end_time_s = 0.0;

  bool collision() const;
  double first_collision_s() const;  ///< earliest over objects, NaN if none
};

/// The evaluation of one object, through the track that holds it (for traces and events).
struct ObjectView {
  bool tracked = false;
  bool threat = false;
  Engagement engagement;
};

/// The closed loop of one encounter: perception → emergency evaluation → supervisor →
/// (pilot | avoider) → velocity loop → attitude loop → mixer → RK4.
/// Construct (allocates), then Step() until done(); Step() itself does not allocate (an
/// avoider's solver may, inside Command()).
class Simulation {
 public:
  /// `avoider` (not owned; nullptr: the pilot's command also in AVOID, i.e. avoider "none").
  explicit Simulation(const Config& config, Avoider* avoider = nullptr);

  /// Advances one dynamics step of sim.dt_s. No-op once done().
  void Step();
  /// Runs Step() until done(), or until `stop` (when given) reads true before a step: false
  /// then, the flight left unfinished. The flag is read once per step, so a stop takes effect
  /// within one step's time.
  bool Run(const std::atomic<bool>* stop = nullptr);
  bool done() const { return done_; }

  std::int64_t step_index() const { return step_; }
  double time_s() const { return static_cast<double>(step_) * config_.sim.dt_s; }
  const StateVector& state() const { return x_; }
  const Allocation& allocation() const { return allocation_; }
  const VelocityCommand& command() const { return command_; }
  const AttitudeSetpoint& setpoint() const { return setpoint_; }
  const VelocityLoopFlags& velocity_flags() const { return velocity_.flags(); }
  /// R_d of object i (config order) at time_s().
  double rd_m(std::size_t object) const;
  /// Ground truth of each object at time_s(), config order.
  const std::vector<ObjectState>& objects() const { return objects_; }
  /// What the onboard stack knows, as of the last perception cycle.
  const Perception& perception() const { return perception_; }
  /// Index into perception().tracks() of the confirmed track nearest object i's truth among
  /// those that detected it, or −1.
  int TrackOf(std::size_t object) const;
  Mode mode() const { return supervisor_.mode(); }
  /// Per object (config order): its evaluation at the last evaluation step.
  const std::vector<ObjectView>& object_views() const { return views_; }
  const RunMetrics& metrics() const { return metrics_; }
  const Config& config() const { return config_; }

 private:
  void Observe();
  void ScorePerception(double t_s);
  void Evaluate(double t_s);
  void AddEvent(const Event& e);

  Config config_;
  std::int64_t total_steps_;
  std::int64_t velocity_period_;
  std::int64_t attitude_period_;
  std::int64_t perception_period_;
  std::int64_t evaluation_period_;
  Avoider* avoider_;
  Supervisor supervisor_;
  std::vector<Threat> threats_;
  std::vector<ObjectView> track_views_;  // per track of the last evaluation (index as in tracks())
  std::vector<ObjectView> views_;
  std::vector<std::pair<int, double>> threat_hold_;  // (track id, held until) for alert persistence
  Eigen::Vector2d avoid_command_ = Eigen::Vector2d::Zero();
  double yaw_at_onset_rad_ = 0.0;
  VelocityController velocity_;
  AttitudeController attitude_;
  Mixer mixer_;
  Dynamics dynamics_;
  StateVector x_;
  Allocation allocation_;
  VelocityCommand command_;
  AttitudeSetpoint setpoint_;
  std::vector<double> nearest_d2_;  // per object: the squared distance of its least R_d so far
  double max_speed2_ = -std::numeric_limits<double>::infinity();  // of metrics_.max_speed_mps
  double max_speed2_in_avoid_ = -std::numeric_limits<double>::infinity();
  std::vector<ObjectState> objects_;
  std::vector<ObjectPath> paths_;  // config order, as objects_
  double max_attitude_rad_;
  Perception perception_;
  RunMetrics metrics_;
  std::int64_t step_ = 0;
  std::int64_t next_perception_ = 0, next_evaluation_ = 0, next_velocity_ = 0, next_attitude_ = 0;
  bool done_ = false;
};

/// Initial heading in radians per UavInit::yaw_deg's rule.
double InitialYaw(const ScenarioConfig& s);

/// The state at t = 0: level, at the start altitude and velocity, body rates zero.
StateVector InitialState(const ScenarioConfig& s);

}  // namespace saa::engine
