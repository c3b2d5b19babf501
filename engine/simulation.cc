#include "engine/simulation.h"

#include <algorithm>
#include <cmath>

#include "engine/angles.h"
#include "engine/pilot.h"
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
std::int64_t StepsPer(double rate_hz, double dt_s) {
  return std::max<std::int64_t>(1, std::llround(1.0 / (rate_hz * dt_s)));
}
}  // namespace

Simulation::Simulation(const Config& config)
    : config_(config),
      total_steps_(std::llround(config.scenario.duration_s / config.sim.dt_s)),
      velocity_period_(StepsPer(config.control.velocity_rate_hz, config.sim.dt_s)),
      attitude_period_(StepsPer(config.control.attitude_rate_hz, config.sim.dt_s)),
      perception_period_(StepsPer(config.perception.lidar.rate_hz, config.sim.dt_s)),
      velocity_(config.control, config.vehicle),
      x_(InitialState(config.scenario)),
      rd_m_(config.scenario.objects.size(), 0.0),
      objects_(config.scenario.objects.size()),
      perception_(config.perception, config.scenario.objects.size(),
                  CounterRng(config.sim.seed, config.sim.encounter, Stream::kLidarNoise)) {
  velocity_.Reset(x_[state::kYaw]);
  metrics_.objects.resize(config.scenario.objects.size());
  command_.z_m = -config.scenario.uav.altitude_m;
  // Start from the hover allocation so that the first trace row shows sensible rotor speeds.
  allocation_ = Allocate(config_.vehicle, {config_.vehicle.mass_kg * config_.vehicle.gravity_mps2, 0, 0, 0});
  Observe();
}

void Simulation::Step() {
  if (done_) return;
  const double t = time_s();
  SaturationCounts& sat = metrics_.saturation;
  if (step_ % perception_period_ == 0) {
    perception_.Update(t, x_, objects_);  // objects_ holds the truth at t (Observe)
    ScorePerception(t);
  }
  if (step_ % velocity_period_ == 0) {
    command_.velocity_mps = PilotCommand(config_.scenario.pilot, t);
    setpoint_ = velocity_.Update(x_, command_);
    const VelocityLoopFlags& f = velocity_.flags();
    ++sat.velocity_updates;
    sat.accel_limited += f.accel_limited;
    sat.tilt_limited += f.tilt_limited;
    sat.thrust_limited += f.thrust_limited;
  }
  if (step_ % attitude_period_ == 0) {
    allocation_ = Allocate(config_.vehicle, AttitudeControl(config_.control, config_.vehicle, x_, setpoint_));
    ++sat.attitude_updates;
    sat.mixer_yaw_reduced += allocation_.yaw_reduced;
    sat.mixer_thrust_clipped += allocation_.thrust_clipped;
    sat.mixer_roll_pitch_reduced += allocation_.roll_pitch_reduced;
  }
  x_ = Rk4Step(config_.vehicle, x_, allocation_.rotor_speeds_radps, config_.sim.dt_s);
  ++step_;
  Observe();
}

void Simulation::Run() {
  while (!done_) Step();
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

void Simulation::ScorePerception(double t_s) {
  const Eigen::Vector2d p(x_[state::kX], x_[state::kY]);
  const double range_max = config_.perception.lidar.range_max_m;
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    ObjectMetrics& m = metrics_.objects[i];
    const int j = TrackOf(i);
    if (j >= 0 && std::isnan(m.first_confirmed_s)) m.first_confirmed_s = t_s;
    if ((objects_[i].center_m - p).norm() - objects_[i].radius_m > range_max) continue;
    if (std::isnan(m.first_in_range_s)) m.first_in_range_s = t_s;
    ++m.in_range_cycles;
    if (j < 0) continue;
    const Track& tr = perception_.tracks()[static_cast<std::size_t>(j)];
    ++m.tracked_cycles;
    m.position_se_sum_m2 += (tr.position_m - objects_[i].center_m).squaredNorm();
    m.velocity_se_sum_m2ps2 += (tr.velocity_mps - objects_[i].velocity_mps).squaredNorm();
  }
}

void Simulation::Observe() {
  using namespace state;
  const double t = time_s();
  metrics_.end_time_s = t;
  const Eigen::Vector2d p(x_[kX], x_[kY]);
  for (std::size_t i = 0; i < rd_m_.size(); ++i) {
    const ObjectState& o = objects_[i] = ObjectAt(config_.scenario.objects[i], t);
    const double rd = SeparationRd(p, o.center_m, o.radius_m, config_.zones.gamma4_m);
    rd_m_[i] = rd;
    ObjectMetrics& m = metrics_.objects[i];
    if (rd < m.min_rd_m) m.min_rd_m = rd, m.t_min_rd_s = t;
    if (rd < 0.0 && !m.collided()) m.first_collision_s = t;
    metrics_.min_rd_m = std::min(metrics_.min_rd_m, rd);
  }
  const double speed = std::hypot(x_[kVx], x_[kVy]);
  if (speed > metrics_.max_speed_mps) metrics_.max_speed_mps = speed, metrics_.t_max_speed_s = t;
  metrics_.max_tilt_rad = std::max({metrics_.max_tilt_rad, std::abs(x_[kRoll]), std::abs(x_[kPitch])});
  metrics_.max_altitude_error_m = std::max(metrics_.max_altitude_error_m, std::abs(x_[kZ] - command_.z_m));

  if (!x_.allFinite()) {
    metrics_.divergence = Divergence::kNonFiniteState;
  } else if (const double lim = DegToRad(config_.sim.max_attitude_deg);
             std::abs(x_[kRoll]) > lim || std::abs(x_[kPitch]) > lim) {
    metrics_.divergence = Divergence::kAttitudeLimit;
  }
  done_ = metrics_.divergence != Divergence::kNone || step_ >= total_steps_;
}

}  // namespace saa::engine
