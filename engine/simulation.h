#pragma once

#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <limits>
#include <span>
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

/// The UAV and one object at one instant, from ground truth (the evidence behind a run's cause:
/// docs/failures.md).
struct Snapshot {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  double t_s = kNaN;
  Eigen::Vector2d uav_position_m{kNaN, kNaN}, uav_velocity_mps{kNaN, kNaN};
  double uav_yaw_rad = kNaN;
  Eigen::Vector2d object_position_m{kNaN, kNaN}, object_velocity_mps{kNaN, kNaN};
  double object_radius_m = kNaN;

  bool known() const { return !std::isnan(t_s); }
  /// Of the object's centre seen from the UAV's nose, in (−π, π], positive to the right (like yaw).
  double BearingRad() const;
  double ObjectSpeedMps() const { return object_velocity_mps.norm(); }
  double RelativeSpeedMps() const { return (object_velocity_mps - uav_velocity_mps).norm(); }
};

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
  /// In range with some of its width inside the LIDAR's field of view (its centre's bearing
  /// within half the field of view plus its angular radius).
  double first_in_view_s = std::numeric_limits<double>::quiet_NaN();
  /// Its first LIDAR return (ground-truth perception: its first cycle in range).
  double first_return_s = std::numeric_limits<double>::quiet_NaN();
  double approach_bearing_rad = std::numeric_limits<double>::quiet_NaN();  ///< its bearing when first in range

  Snapshot at_first_threat;  ///< at its first threat: the alert
  /// At its contact: its first collision, or without one its closest approach (min R_d). The
  /// perception fields hold at the last perception cycle before the contact.
  Snapshot at_contact;
  double last_confirmed_s = std::numeric_limits<double>::quiet_NaN();  ///< last held by a confirmed track before the contact
  bool tracked_at_contact = false;
  bool in_view_at_contact = false;
  /// Simulated time it spent (ground truth) in the UAV's zones Ω, A and C, sampled at every
  /// perception cycle.
  double time_in_omega_s = 0.0, time_in_a_s = 0.0, time_in_c_s = 0.0;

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
  double first_fallback_s = std::numeric_limits<double>::quiet_NaN();  ///< the first solve that used the fallback
  double max_speed_in_avoid_mps = 0.0;  ///< overshoot = this − r_max (only meaningful if AVOID occurred)
  /// The largest horizontal distance between the UAV and the pilot's intended path: the track
  /// the pilot's velocity commands alone, followed exactly from the start, would have flown
  /// over the whole encounter (docs/model.md, "Metrics"). A cross-track distance: a UAV that
  /// only falls behind on the track deviates by nothing. Read at every velocity-loop update.
  double max_path_deviation_m = 0.0;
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
  /// Step() in parts, for flying several simulations in lockstep (FlyInLockstep): the loops
  /// that run before the mixer (perception, evaluation, avoider, velocity and attitude loops);
  /// when the attitude loop ran (mix_pending()), the mixer's allocation of its demand(),
  /// applied; the dynamics step's inputs, for Rk4Lanes; and, given its result, the step's end
  /// (the truth checks, done()). Control(); if mix_pending(), ApplyAllocation of AllocateLanes
  /// on demand(); Rk4Lanes on LoadStep()'s inputs with sim.dt_s; then Advance(next): that is
  /// Step(), bit for bit. Only while !done().
  void Control();
  bool mix_pending() const { return mix_pending_; }
  const Inputs& demand() const { return demand_; }
  void ApplyAllocation(const Allocation& a);
  template <typename T>
  void ApplyAllocation(const AllocationLanes<T>& a, int lane) {
    Allocation one;
    for (int i = 0; i < 4; ++i)
      one.rotor_speeds_radps[i] = GetLane(a.rotor_speeds[i], lane), one.applied[i] = GetLane(a.applied[i], lane);
    one.roll_pitch_reduced = LaneSet(a.roll_pitch_reduced, lane), one.thrust_clipped = LaneSet(a.thrust_clipped, lane);
    one.yaw_reduced = LaneSet(a.yaw_reduced, lane);
    ApplyAllocation(one);
  }
  void LoadStep(StepLanes<double>& s) const;
  const VehicleConstants<double>& vehicle_constants() const { return dynamics_.constants(); }
  const MixerConstants<double>& mixer_constants() const { return mixer_.constants(); }
  template <typename T>
  void Advance(const StepLanes<T>& s, int lane) {
    for (int i = 0; i < 12; ++i) x_[i] = GetLane(s.next[i], lane);
    Advance();
  }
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
  void Advance();
  void Observe();
  void ScorePerception(double t_s);
  void Evaluate(double t_s);
  void AddEvent(const Event& e);
  void Finish();  // the metrics that are only put together when the run ends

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
  // The pilot's intended path: the vertices of its track (where its commands change, and its
  // ends), and the least squared distance to it seen so far.
  std::vector<Eigen::Vector2d> intended_path_m_;
  double max_deviation2_m2_ = 0.0;
  double PathDeviation2(const Eigen::Vector2d& p) const;
  double yaw_at_onset_rad_ = 0.0;
  VelocityController velocity_;
  AttitudeController attitude_;
  Mixer mixer_;
  Dynamics dynamics_;
  StateVector x_;
  Allocation allocation_;
  Inputs demand_ = Inputs::Zero();  // the attitude loop's last demand
  bool mix_pending_ = false;        // the attitude loop ran this step and its demand awaits the mixer
  VelocityCommand command_;
  AttitudeSetpoint setpoint_;
  std::vector<double> nearest_d2_;  // per object: the squared distance of its least R_d so far
  // Per object: the squared centre distances that bound Ω, A and C (d ≤ γ4, γ3, γ2).
  std::vector<std::array<double, 3>> zone_d2_;
  // Per object, as of the last perception cycle: for the record of its contact.
  struct Seen {
    double last_confirmed_s = std::numeric_limits<double>::quiet_NaN();
    bool tracked = false, in_view = false;
  };
  std::vector<Seen> seen_;
  struct Contact {
    double t_s = std::numeric_limits<double>::quiet_NaN();
    std::array<double, 5> uav{};  // x, y, vx, vy, yaw
    Seen seen;
  };
  std::vector<Contact> contact_;                          // per object, as Observe() last found it
  std::vector<std::array<std::int64_t, 4>> zone_cycles_;  // per object: perception cycles in Ω, A, C, beyond
  std::size_t unreturned_;                                // objects without a LIDAR return yet
  double half_fov_cos_, half_fov_sin_;                    // of half the LIDAR's field of view
  Snapshot SnapshotOf(std::size_t object, double t_s) const;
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

/// Flies every simulation in `sims` (at most four) to done() side by side on this core: each
/// keeps its own loops, avoider, perception and events (Control(), Advance()), while their
/// dynamics steps run together in the lanes of one vector (Rk4Lanes: Double2 for two, Double4
/// for three or four). Each simulation's result is the bits that Run() gives it alone, whatever
/// flies beside it and whenever it ends. An exception from one simulation ends only its flight:
/// errors[i] (sized as sims) holds it, and the others fly on. Returns false, leaving the flights
/// unfinished, if `stop` reads true before a step.
bool FlyInLockstep(std::span<Simulation* const> sims, std::span<std::exception_ptr> errors,
                   const std::atomic<bool>* stop = nullptr);

/// How many simulations FlyInLockstep flies best together on this build: 4 with AVX (one
/// register), else 2 (without AVX a four-lane vector is emulated lane by lane).
int LockstepWidth();

/// Initial heading in radians per UavInit::yaw_deg's rule.
double InitialYaw(const ScenarioConfig& s);

/// The state at t = 0: level, at the start altitude and velocity, body rates zero.
StateVector InitialState(const ScenarioConfig& s);

}  // namespace saa::engine
