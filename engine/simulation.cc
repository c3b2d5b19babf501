#include "engine/simulation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "engine/angles.h"
#include "engine/pilot.h"
#include "engine/simd.h"
#include "engine/world.h"

namespace saa::engine {

std::string_view ToString(Divergence d) {
  switch (d) {
    case Divergence::kNone: return "none";
    case Divergence::kNonFiniteState: return "non-finite state";
    case Divergence::kAttitudeLimit: return "attitude beyond sim.max_attitude_deg";
  }
  return "unknown";
}

std::string_view ToString(EventType t) {
  switch (t) {
    case EventType::kZone: return "zone";
    case EventType::kThreatOn: return "threat_on";
    case EventType::kThreatOff: return "threat_off";
    case EventType::kMode: return "mode";
    case EventType::kCollision: return "collision";
  }
  return "?";
}

bool RunMetrics::collision() const {
  return std::any_of(objects.begin(), objects.end(), [](const ObjectMetrics& o) { return o.collided(); });
}

double RunMetrics::first_collision_s() const {
  double t = std::numeric_limits<double>::quiet_NaN();
  for (const ObjectMetrics& o : objects) {
    if (o.collided() && (std::isnan(t) || o.first_collision_s < t)) t = o.first_collision_s;
  }
  return t;
}

namespace {
std::int64_t StepsPer(double rate_hz, double dt_s) {
  return std::max<std::int64_t>(1, std::llround(1.0 / (rate_hz * dt_s)));
}
}  // namespace

double Snapshot::BearingRad() const {
  const Eigen::Vector2d r = object_position_m - uav_position_m;
  return WrapAngle(std::atan2(r.y(), r.x()) - uav_yaw_rad);
}

double ObjectMetrics::position_rmse_m() const {
  return tracked_cycles > 0 ? std::sqrt(position_se_sum_m2 / static_cast<double>(tracked_cycles))
                            : std::numeric_limits<double>::quiet_NaN();
}

double ObjectMetrics::velocity_rmse_mps() const {
  return tracked_cycles > 0 ? std::sqrt(velocity_se_sum_m2ps2 / static_cast<double>(tracked_cycles))
                            : std::numeric_limits<double>::quiet_NaN();
}

double InitialYaw(const ScenarioConfig& s) {
  if (s.uav.yaw_deg) return WrapAngle(DegToRad(*s.uav.yaw_deg));
  if (s.uav.velocity_mps.norm() > 0.0) return std::atan2(s.uav.velocity_mps.y(), s.uav.velocity_mps.x());
  const Eigen::Vector2d cmd = PilotCommand(s.pilot, 0.0);
  if (cmd.norm() > 0.0) return std::atan2(cmd.y(), cmd.x());
  return 0.0;
}

StateVector InitialState(const ScenarioConfig& s) {
  using namespace state;
  StateVector x = StateVector::Zero();
  x[kX] = s.uav.position_m.x();
  x[kY] = s.uav.position_m.y();
  x[kZ] = -s.uav.altitude_m;
  x[kVx] = s.uav.velocity_mps.x();
  x[kVy] = s.uav.velocity_mps.y();
  x[kYaw] = InitialYaw(s);
  return x;
}

namespace {
constexpr std::size_t kEventCapacity = 4096;

std::int64_t EvaluationPeriod(const Config& c) {
  if (c.evaluation.rate_hz > 0.0) return StepsPer(c.evaluation.rate_hz, c.sim.dt_s);
  return c.perception.mode == PerceptionMode::kLidar ? StepsPer(c.perception.lidar.rate_hz, c.sim.dt_s)
                                                     : StepsPer(c.control.velocity_rate_hz, c.sim.dt_s);
}
}  // namespace

Simulation::Simulation(const Config& config, Avoider* avoider)
    : config_(config),
      total_steps_(std::llround(config.scenario.duration_s / config.sim.dt_s)),
      velocity_period_(StepsPer(config.control.velocity_rate_hz, config.sim.dt_s)),
      attitude_period_(StepsPer(config.control.attitude_rate_hz, config.sim.dt_s)),
      // Ground-truth perception refreshes at every evaluation.
      perception_period_(config.perception.mode == PerceptionMode::kLidar
                             ? StepsPer(config.perception.lidar.rate_hz, config.sim.dt_s)
                             : EvaluationPeriod(config)),
      evaluation_period_(EvaluationPeriod(config)),
      avoider_(avoider),
      supervisor_(config.supervisor),
      velocity_(config.control, config.vehicle),
      attitude_(config.control, config.vehicle),
      mixer_(config.vehicle),
      dynamics_(config.vehicle),
      x_(InitialState(config.scenario)),
      nearest_d2_(config.scenario.objects.size(), std::numeric_limits<double>::infinity()),
      seen_(config.scenario.objects.size()),
      unreturned_(config.scenario.objects.size()),
      half_fov_cos_(std::cos(DegToRad(config.perception.lidar.fov_deg) / 2.0)),
      half_fov_sin_(std::sin(DegToRad(config.perception.lidar.fov_deg) / 2.0)),
      objects_(config.scenario.objects.size()),
      max_attitude_rad_(DegToRad(config.sim.max_attitude_deg)),
      perception_(config.perception, config.scenario.objects.size(),
                  CounterRng(config.sim.seed, config.sim.encounter, Stream::kLidarNoise)) {
  velocity_.Reset(x_[state::kYaw]);
  {
    // The intended track: from the start, each of the pilot's commands held until the next one
    // (a schedule's steps), to the end of the encounter.
    const PilotConfig& pilot = config.scenario.pilot;
    const double end = config.scenario.duration_s;
    Eigen::Vector2d at(x_[state::kX], x_[state::kY]);
    intended_path_m_.push_back(at);
    double t = 0.0;
    if (pilot.model == PilotModel::kSchedule) {
      for (const PilotStep& step : pilot.steps) {
        const double until = std::min(step.t_s, end);
        if (until > t) at += PilotCommand(pilot, t) * (until - t), t = until, intended_path_m_.push_back(at);
      }
    }
    if (end > t) intended_path_m_.push_back(at + PilotCommand(pilot, t) * (end - t));
  }
  paths_.reserve(config.scenario.objects.size());
  for (const ObjectConfig& o : config.scenario.objects) paths_.emplace_back(o);
  for (std::size_t i = 0; i < paths_.size(); ++i) objects_[i] = paths_[i].At(0.0);  // what Observe() updates
  for (const ObjectConfig& o : config.scenario.objects) {
    const ZonesConfig& z = config.zones;
    const auto square = [](double d) { return d * d; };
    zone_d2_.push_back({square(z.gamma4_m + o.radius_m), square(z.gamma3_m + o.radius_m), square(z.gamma2_m + o.radius_m)});
  }
  metrics_.objects.resize(config.scenario.objects.size());
  contact_.resize(config.scenario.objects.size());
  zone_cycles_.resize(config.scenario.objects.size());
  metrics_.events.reserve(kEventCapacity);
  const auto max_tracks = static_cast<std::size_t>(std::max<int>(config.perception.tracking.max_tracks,
                                                                  static_cast<int>(config.scenario.objects.size())));
  threats_.reserve(max_tracks);
  track_views_.reserve(max_tracks);
  threat_hold_.reserve(max_tracks);
  views_.resize(config.scenario.objects.size());
  if (avoider_) avoider_->Reset();
  command_.z_m = -config.scenario.uav.altitude_m;
  // Start from the hover allocation so that the first trace row shows sensible rotor speeds.
  allocation_ = mixer_.Allocate({config_.vehicle.mass_kg * config_.vehicle.gravity_mps2, 0, 0, 0});
  Observe();
}

void Simulation::Step() {
  if (done_) return;
  Control();
  if (mix_pending_) ApplyAllocation(mixer_.Allocate(demand_));
  x_ = dynamics_.Step(x_, allocation_.rotor_speeds_radps, allocation_.applied, config_.sim.dt_s);
  Advance();
}

void Simulation::ApplyAllocation(const Allocation& a) {
  mix_pending_ = false;
  allocation_ = a;
  SaturationCounts& sat = metrics_.saturation;
  sat.mixer_yaw_reduced += allocation_.yaw_reduced;
  sat.mixer_thrust_clipped += allocation_.thrust_clipped;
  sat.mixer_roll_pitch_reduced += allocation_.roll_pitch_reduced;
}

void Simulation::LoadStep(StepLanes<double>& s) const {
  dynamics_.Load(x_, allocation_.rotor_speeds_radps, allocation_.applied, Eigen::Vector3d::Zero(), s);
}

void Simulation::Control() {
  const double t = time_s();
  SaturationCounts& sat = metrics_.saturation;
  // Each loop runs when the step index reaches its next multiple of the loop's period: the same
  // as step_ % period == 0 without four 64-bit divisions per step.
  if (step_ == next_perception_) {
    next_perception_ += perception_period_;
    perception_.Update(t, x_, objects_);  // objects_ holds the truth at t (Observe)
    ScorePerception(t);
  }
  if (step_ == next_evaluation_) {
    next_evaluation_ += evaluation_period_;
    Evaluate(t);
  }
  if (step_ == next_velocity_) {
    next_velocity_ += velocity_period_;
    // The UAV's distance from the pilot's intended track, read at the loop that follows commands.
    if (const double d2 = PathDeviation2({x_[state::kX], x_[state::kY]}); d2 > max_deviation2_m2_) {
      max_deviation2_m2_ = d2;
      metrics_.avoidance.max_path_deviation_m = std::sqrt(d2);
    }
    switch (supervisor_.mode()) {
      case Mode::kPilot: command_.velocity_mps = PilotCommand(config_.scenario.pilot, t); break;
      case Mode::kAvoid: command_.velocity_mps = avoid_command_; break;
      // The paper holds the last avoidance command; the hover hand-back brakes to zero.
      case Mode::kCoast: command_.velocity_mps = supervisor_.hovering() ? Eigen::Vector2d::Zero() : avoid_command_; break;
    }
    setpoint_ = velocity_.Update(x_, command_);
    const VelocityLoopFlags& f = velocity_.flags();
    ++sat.velocity_updates;
    sat.accel_limited += f.accel_limited;
    sat.tilt_limited += f.tilt_limited;
    sat.thrust_limited += f.thrust_limited;
  }
  if (step_ == next_attitude_) {
    next_attitude_ += attitude_period_;
    demand_ = attitude_.Update(x_, setpoint_);
    mix_pending_ = true;
    ++sat.attitude_updates;
  }
}

void Simulation::Advance() {
  ++step_;
  Observe();
}

double Simulation::PathDeviation2(const Eigen::Vector2d& p) const {
  double best = (p - intended_path_m_.front()).squaredNorm();
  for (std::size_t i = 1; i < intended_path_m_.size(); ++i) {
    const Eigen::Vector2d a = intended_path_m_[i - 1], ab = intended_path_m_[i] - a;
    const double len2 = ab.squaredNorm();
    const double f = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (p - a - f * ab).squaredNorm());
  }
  return best;
}

bool Simulation::Run(const std::atomic<bool>* stop) {
  while (!done_) {
    if (stop && stop->load(std::memory_order_relaxed)) return false;
    Step();
  }
  return true;
}

double Simulation::rd_m(std::size_t object) const {
  const ObjectState& o = objects_[object];
  return SeparationRd({x_[state::kX], x_[state::kY]}, o.center_m, o.radius_m, config_.zones.gamma4_m);
}

int Simulation::TrackOf(std::size_t object) const {
  const std::vector<Track>& tracks = perception_.tracks();
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (std::size_t j = 0; j < tracks.size(); ++j) {
    const Track& tr = tracks[j];
    if (!tr.confirmed || tr.truth_object != static_cast<int>(object)) continue;
    const double d2 = (tr.position_m - objects_[object].center_m).squaredNorm();
    if (d2 < best_d2) best_d2 = d2, best = static_cast<int>(j);
  }
  return best;
}

void Simulation::AddEvent(const Event& e) {
  if (metrics_.events.size() < kEventCapacity) {
    metrics_.events.push_back(e);
  } else {
    ++metrics_.avoidance.events_dropped;
  }
}

void Simulation::Evaluate(double t_s) {
  using namespace state;
  const Eigen::Vector2d p(x_[kX], x_[kY]), v(x_[kVx], x_[kVy]);
  const ZonesConfig& zones = config_.zones;
  const std::vector<Track>& tracks = perception_.tracks();
  threats_.clear();
  track_views_.assign(tracks.size(), ObjectView{});  // within the reserved capacity
  std::erase_if(threat_hold_, [&](const auto& h) { return h.second <= t_s; });  // expired holds
  bool any_in_d = false;
  for (std::size_t j = 0; j < tracks.size(); ++j) {
    const Track& tr = tracks[j];
    if (!tr.confirmed) continue;
    const Engagement e = Engage(p, v, tr.position_m, tr.velocity_mps, tr.radius_m, zones, config_.evaluation.ttc);
    bool threat = IsThreat(e, zones);
    if (config_.evaluation.alert_persistence_s > 0.0) {  // hold a threat for a minimum time
      auto it = std::find_if(threat_hold_.begin(), threat_hold_.end(), [&](const auto& h) { return h.first == tr.id; });
      if (threat) {
        const double until = t_s + config_.evaluation.alert_persistence_s;
        if (it != threat_hold_.end()) it->second = until;
        else if (threat_hold_.size() < threat_hold_.capacity()) threat_hold_.emplace_back(tr.id, until);
      } else if (it != threat_hold_.end() && t_s < it->second) {
        threat = true;
      }
    }
    any_in_d |= e.zone != Zone::kOutside;
    if (threat) threats_.push_back({tr.position_m, tr.velocity_mps, tr.radius_m, e, tr.id});
    track_views_[j] = {true, threat, e};
  }

  const Mode before = supervisor_.mode();
  const Mode mode = supervisor_.Update(t_s, !threats_.empty(), any_in_d);
  AvoidanceMetrics& am = metrics_.avoidance;
  if (mode != before) {
    ++am.mode_changes;
    AddEvent({t_s, EventType::kMode, 0, Zone::kOutside, mode});
    if (mode == Mode::kAvoid && before == Mode::kPilot) {
      ++am.interventions;
      yaw_at_onset_rad_ = x_[kYaw];
      if (std::isnan(am.first_trigger_s)) am.first_trigger_s = t_s;
    }
  }
  if (mode == Mode::kAvoid) {
    const Eigen::Vector2d pilot = PilotCommand(config_.scenario.pilot, t_s);
    if (avoider_) {
      AvoiderInput in;
      in.t_s = t_s;
      in.uav_position_m = p;
      in.uav_velocity_mps = v;
      in.uav_yaw_rad = WrapAngle(x_[kYaw]);
      in.yaw_at_onset_rad = WrapAngle(yaw_at_onset_rad_);
      in.altitude_m = -x_[kZ];
      in.pilot_velocity_mps = pilot;
      in.r_max_mps = config_.avoider.r_max_mps;
      in.uav_radius_m = zones.gamma4_m;
      in.threats = threats_;
      in.tracks = tracks;
      in.scan = &perception_.scan();
      const auto start = std::chrono::steady_clock::now();
      const AvoiderOutput out = avoider_->Command(in);
      const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
      if (out.solved) {
        ++am.solves;
        am.solve_time_total_us += us;
        am.solve_time_max_us = std::max(am.solve_time_max_us, us);
      } else {
        ++am.held_commands;
      }
      am.solver_evaluations += out.evaluations;
      am.solver_stopped += out.solved && out.status == SolveStatus::kStopped;
      if (out.solved && out.status == SolveStatus::kFallback) {
        ++am.solver_fallbacks;
        if (std::isnan(am.first_fallback_s)) am.first_fallback_s = t_s;
      }
      avoid_command_ = out.velocity_mps.allFinite() ? out.velocity_mps : Eigen::Vector2d::Zero();
      if (std::isfinite(out.altitude_m)) command_.z_m = -out.altitude_m;
    } else {
      avoid_command_ = pilot;
    }
  }

  // Per object, through the track that holds it: views for traces, events on change.
  for (std::size_t i = 0; i < views_.size(); ++i) {
    const int j = TrackOf(i);  // confirmed, so evaluated above
    const ObjectView now = j >= 0 ? track_views_[static_cast<std::size_t>(j)] : ObjectView{};
    const ObjectView& was = views_[i];
    const int object = static_cast<int>(i) + 1;
    if (now.engagement.zone != was.engagement.zone) AddEvent({t_s, EventType::kZone, object, now.engagement.zone, mode});
    if (now.threat != was.threat) {
      AddEvent({t_s, now.threat ? EventType::kThreatOn : EventType::kThreatOff, object, now.engagement.zone, mode});
      if (now.threat && std::isnan(metrics_.objects[i].first_threat_s)) {
        metrics_.objects[i].first_threat_s = t_s;
        metrics_.objects[i].at_first_threat = SnapshotOf(i, t_s);
      }
    }
    views_[i] = now;
  }
}

Snapshot Simulation::SnapshotOf(std::size_t object, double t_s) const {
  using namespace state;
  Snapshot s;
  s.t_s = t_s;
  s.uav_position_m = {x_[kX], x_[kY]};
  s.uav_velocity_mps = {x_[kVx], x_[kVy]};
  s.uav_yaw_rad = WrapAngle(x_[kYaw]);
  s.object_position_m = objects_[object].center_m;
  s.object_velocity_mps = objects_[object].velocity_mps;
  s.object_radius_m = objects_[object].radius_m;
  return s;
}

void Simulation::ScorePerception(double t_s) {
  const Eigen::Vector2d p(x_[state::kX], x_[state::kY]);
  const double range_max = config_.perception.lidar.range_max_m;
  const bool lidar = config_.perception.mode == PerceptionMode::kLidar;
  // The nose, for the field of view: an object is in view when the angle between the nose and
  // its centre is at most half the field of view plus its angular radius hw (sin hw = λ / d),
  // compared by cosines (both angles lie in [0, π]) without an inverse trigonometric call.
  const double yaw = x_[state::kYaw];
  const Eigen::Vector2d nose(std::cos(yaw), std::sin(yaw));
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    ObjectMetrics& m = metrics_.objects[i];
    Seen& seen = seen_[i];
    const int j = TrackOf(i);
    if (j >= 0 && std::isnan(m.first_confirmed_s)) m.first_confirmed_s = t_s;
    seen.tracked = j >= 0, seen.in_view = false;
    if (j >= 0) seen.last_confirmed_s = t_s;
    const Eigen::Vector2d r = objects_[i].center_m - p;
    // Perception cycles in each zone, by the truth: Ω, A, C or beyond.
    const double d2 = r.squaredNorm();
    const std::array<double, 3>& z = zone_d2_[i];
    ++zone_cycles_[i][static_cast<std::size_t>(d2 > z[0]) + (d2 > z[1]) + (d2 > z[2])];
    const double distance = std::sqrt(d2);
    if (distance - objects_[i].radius_m > range_max) continue;
    const double sin_hw = objects_[i].radius_m / distance;
    if (!(sin_hw < 1.0) || half_fov_cos_ <= -1.0) {  // inside the object, or a 360° field of view
      seen.in_view = true;
    } else {
      const double cos_hw = std::sqrt(1.0 - sin_hw * sin_hw);
      const double cos_max = half_fov_cos_ * cos_hw - half_fov_sin_ * sin_hw;  // cos(half fov + hw)
      seen.in_view = half_fov_sin_ * cos_hw + half_fov_cos_ * sin_hw < 0.0 || r.dot(nose) >= cos_max * distance;
    }
    if (std::isnan(m.first_in_range_s)) {
      m.first_in_range_s = t_s;
      m.approach_bearing_rad = WrapAngle(std::atan2(r.y(), r.x()) - yaw);
    }
    if (seen.in_view && std::isnan(m.first_in_view_s)) m.first_in_view_s = t_s;
    if (!lidar && std::isnan(m.first_return_s)) m.first_return_s = t_s, --unreturned_;
    ++m.in_range_cycles;
    if (j < 0) continue;
    const Track& tr = perception_.tracks()[static_cast<std::size_t>(j)];
    ++m.tracked_cycles;
    m.position_se_sum_m2 += (tr.position_m - objects_[i].center_m).squaredNorm();
    m.velocity_se_sum_m2ps2 += (tr.velocity_mps - objects_[i].velocity_mps).squaredNorm();
  }
  if (!lidar || unreturned_ == 0) return;
  const LidarScan& scan = perception_.scan();
  for (const int k : scan.hit_beams) {
    const int object = scan.object[static_cast<std::size_t>(k)];
    if (object < 0 || !scan.has_return(k)) continue;
    double& first = metrics_.objects[static_cast<std::size_t>(object)].first_return_s;
    if (std::isnan(first)) first = t_s, --unreturned_;
  }
}

void Simulation::Observe() {
  using namespace state;
  const double t = time_s();
  metrics_.end_time_s = t;
  const Eigen::Vector2d p(x_[kX], x_[kY]);
  // Minima and maxima of square roots, taken without a square root per step: R_d and the speed do
  // not decrease as their squares grow (SeparationRdOfSquared), so a step whose square does not
  // beat the best square so far cannot beat the best value either, and is passed over. A step
  // that does is evaluated exactly as before, so the metrics are the same bits.
  const std::size_t n = objects_.size();
  for (std::size_t i = 0; i < n; ++i) {
    ObjectState& o = objects_[i];
    // On a straight path only the centre moves: it is written alone, in place.
    if (paths_[i].straight()) {
      o.center_m = paths_[i].CenterOnLine(t);
    } else {
      o = paths_[i].At(t);
    }
    const double d2 = (p - o.center_m).squaredNorm();
    if (!(d2 < nearest_d2_[i])) continue;  // also NaN, which never lowers a minimum
    nearest_d2_[i] = d2;
    const double rd = SeparationRdOfSquared(d2, o.radius_m, config_.zones.gamma4_m);
    ObjectMetrics& m = metrics_.objects[i];
    if (rd < m.min_rd_m) {
      m.min_rd_m = rd, m.t_min_rd_s = t;
      // A new contact, the closest so far or the first collision: the UAV's state and what the
      // stack saw, kept; the object's own state is its path's at t, found when the run ends.
      if (!m.collided()) contact_[i] = {t, {x_[kX], x_[kY], x_[kVx], x_[kVy], x_[kYaw]}, seen_[i]};
    }
    // A first collision is always a new minimum: before it, every R_d was ≥ 0.
    if (rd < 0.0 && !m.collided()) {
      m.first_collision_s = t;
      AddEvent({t, EventType::kCollision, static_cast<int>(i) + 1, Zone::kOmega, supervisor_.mode()});
    }
    metrics_.min_rd_m = std::min(metrics_.min_rd_m, rd);
  }
  const double speed2 = x_[kVx] * x_[kVx] + x_[kVy] * x_[kVy];
  if (step_ > 0) {
    if (supervisor_.mode() == Mode::kAvoid) {
      metrics_.avoidance.time_in_avoid_s += config_.sim.dt_s;
      if (speed2 > max_speed2_in_avoid_) {
        max_speed2_in_avoid_ = speed2;
        metrics_.avoidance.max_speed_in_avoid_mps = std::max(metrics_.avoidance.max_speed_in_avoid_mps, std::sqrt(speed2));
      }
    } else if (supervisor_.mode() == Mode::kCoast) {
      metrics_.avoidance.time_in_coast_s += config_.sim.dt_s;
    }
  }
  if (speed2 > max_speed2_) {
    max_speed2_ = speed2;
    const double speed = std::sqrt(speed2);
    if (speed > metrics_.max_speed_mps) metrics_.max_speed_mps = speed, metrics_.t_max_speed_s = t;
  }
  metrics_.max_tilt_rad = std::max({metrics_.max_tilt_rad, std::abs(x_[kRoll]), std::abs(x_[kPitch])});
  metrics_.max_altitude_error_m = std::max(metrics_.max_altitude_error_m, std::abs(x_[kZ] - command_.z_m));

  if (!AllFinite(x_)) {
    metrics_.divergence = Divergence::kNonFiniteState;
  } else if (std::abs(x_[kRoll]) > max_attitude_rad_ || std::abs(x_[kPitch]) > max_attitude_rad_) {
    metrics_.divergence = Divergence::kAttitudeLimit;
  }
  done_ = metrics_.divergence != Divergence::kNone || step_ >= total_steps_;
  if (done_) Finish();
}

void Simulation::Finish() {
  if (avoider_) {  // the avoider's raw solver statuses, once, at the end
    for (const SolverStatusCount& st : avoider_->solver_statuses()) {
      if (st.count > 0) metrics_.avoidance.solver_statuses.emplace_back(std::string(st.status), st.count);
    }
  }
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    ObjectMetrics& m = metrics_.objects[i];
    const std::array<std::int64_t, 4>& cycles = zone_cycles_[i];
    const double period = static_cast<double>(perception_period_) * config_.sim.dt_s;
    m.time_in_omega_s = static_cast<double>(cycles[0]) * period;
    m.time_in_a_s = static_cast<double>(cycles[1]) * period;
    m.time_in_c_s = static_cast<double>(cycles[2]) * period;
    const Contact& c = contact_[i];
    if (std::isnan(c.t_s)) continue;
    const ObjectState o = paths_[i].At(c.t_s);
    Snapshot& s = m.at_contact;
    s.t_s = c.t_s;
    s.uav_position_m = {c.uav[0], c.uav[1]};
    s.uav_velocity_mps = {c.uav[2], c.uav[3]};
    s.uav_yaw_rad = WrapAngle(c.uav[4]);
    s.object_position_m = o.center_m, s.object_velocity_mps = o.velocity_mps, s.object_radius_m = o.radius_m;
    m.last_confirmed_s = c.seen.last_confirmed_s;
    m.tracked_at_contact = c.seen.tracked, m.in_view_at_contact = c.seen.in_view;
  }
}

namespace {

// FlyInLockstep for T's lanes (sims.size() ≤ its lane count). A lane with nothing to fly, or
// done, steps the zero state with zero inputs: finite, so it never sends the lanes' trigonometry
// down its lane-by-lane path, and its result is never read.
template <typename T>
bool FlyLanes(std::span<Simulation* const> sims, std::span<std::exception_ptr> errors, const std::atomic<bool>* stop) {
  constexpr int kWidth = kLaneCount<T>;
  const int n = static_cast<int>(sims.size());
  const StepLanes<double> idle{};
  VehicleConstants<T> c{};
  MixerConstants<T> mixer{};
  AllocationLanes<T> mix{};
  StepLanes<T> lanes;
  T dt{};
  bool active[kWidth] = {};
  int left = 0;
  for (int k = 0; k < kWidth; ++k) {
    Simulation* const sim = k < n ? sims[static_cast<std::size_t>(k)] : sims[0];
    SetLane(c, k, sim->vehicle_constants());
    SetLane(mixer, k, sim->mixer_constants());
    SetLane(dt, k, sim->config().sim.dt_s);
    SetLane(lanes, k, idle);
    active[k] = k < n && !sim->done();
    left += active[k];
  }
  const auto retire = [&](int k) {
    active[k] = false, --left;
    SetLane(lanes, k, idle);
  };
  while (left > 0) {
    if (stop && stop->load(std::memory_order_relaxed)) return false;
    bool mixing = false;
    for (int k = 0; k < kWidth; ++k) {
      if (!active[k]) continue;
      Simulation& sim = *sims[static_cast<std::size_t>(k)];
      try {
        sim.Control();
      } catch (...) {
        errors[static_cast<std::size_t>(k)] = std::current_exception();
        retire(k);
        continue;
      }
      // A lane whose attitude loop did not run mixes zeros, and its result is not read.
      const bool pending = sim.mix_pending();
      for (int i = 0; i < 4; ++i) SetLane(mix.demanded[i], k, pending ? sim.demand()[i] : 0.0);
      mixing = mixing || pending;
    }
    if (mixing) AllocateLanes(mixer, mix);
    for (int k = 0; k < kWidth; ++k) {
      if (!active[k]) continue;
      Simulation& sim = *sims[static_cast<std::size_t>(k)];
      if (sim.mix_pending()) sim.ApplyAllocation(mix, k);
      StepLanes<double> one;
      sim.LoadStep(one);
      SetLane(lanes, k, one);
    }
    Rk4Lanes(c, lanes, dt);
    for (int k = 0; k < kWidth; ++k) {
      if (!active[k]) continue;
      Simulation& sim = *sims[static_cast<std::size_t>(k)];
      try {
        sim.Advance(lanes, k);
        if (sim.done()) retire(k);
      } catch (...) {
        errors[static_cast<std::size_t>(k)] = std::current_exception();
        retire(k);
      }
    }
  }
  return true;
}

}  // namespace

bool FlyInLockstep(std::span<Simulation* const> sims, std::span<std::exception_ptr> errors, const std::atomic<bool>* stop) {
  if (sims.empty()) return true;
  if (errors.size() != sims.size() || sims.size() > 4) {
    throw std::invalid_argument("FlyInLockstep: one error slot per simulation, and at most four simulations");
  }
  switch (sims.size()) {
    case 1:
      return FlyLanes<double>(sims, errors, stop);
    case 2:
      return FlyLanes<Double2>(sims, errors, stop);
    default:
      return FlyLanes<Double4>(sims, errors, stop);
  }
}

int LockstepWidth() {
#if defined(__AVX__)
  return 4;
#else
  return 2;
#endif
}

}  // namespace saa::engine
