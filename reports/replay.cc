#include "reports/replay.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

#include "avoiders/avoider.h"
#include "engine/angles.h"
#include "reports/text.h"
#include "runner/executor.h"
#include "runner/record.h"
#include "runner/versions.h"

namespace saa::reports {

using engine::RunMetrics;
using json = nlohmann::ordered_json;
using runner::NumberOrNull;
using runner::SolverStatusesJson;

SampleSchedule::SampleSchedule(double rate_hz, double dt_s)
    : period_(std::max<std::int64_t>(1, std::llround(1.0 / (rate_hz * dt_s)))) {}

bool SampleSchedule::Due(const engine::Simulation& sim) const {
  return sim.step_index() == 0 || sim.step_index() % period_ == 0 || sim.done();
}

TraceRecorder::TraceRecorder(const engine::Config& config) : schedule_(config.sim.trace_rate_hz, config.sim.dt_s) {
  using K = TraceKind;
  const auto add = [&](const std::string& name, K kind = K::kNumber) { columns_.push_back({name, kind}); };
  for (const char* name : {"t_s",
                           "x_m",
                           "y_m",
                           "z_m",
                           "vx_mps",
                           "vy_mps",
                           "vz_mps",
                           "roll_rad",
                           "pitch_rad",
                           "yaw_rad",
                           "roll_rate_radps",
                           "pitch_rate_radps",
                           "yaw_rate_radps",
                           "rotor1_radps",
                           "rotor2_radps",
                           "rotor3_radps",
                           "rotor4_radps",
                           "cmd_vx_mps",
                           "cmd_vy_mps",
                           "cmd_z_m",
                           "roll_d_rad",
                           "pitch_d_rad",
                           "yaw_d_rad",
                           "thrust_n"}) {
    add(name);
  }
  for (const char* name : {"accel_limited", "tilt_limited", "thrust_limited", "mixer_yaw_reduced", "mixer_thrust_clipped"}) {
    add(name, K::kFlag);
  }
  const std::size_t n = config.scenario.objects.size();
  for (std::size_t i = 1; i <= n; ++i) add("rd" + std::to_string(i) + "_m");
  add("mode", K::kMode), add("cmd_speed_mps"), add("cmd_heading_rad"), add("tracks_confirmed", K::kInteger);
  for (std::size_t i = 1; i <= n; ++i) {
    const std::string o = "obj" + std::to_string(i) + "_";
    add(o + "sigma_dot_radps", K::kOptional), add(o + "range_rate_mps", K::kOptional), add(o + "ttc_s", K::kOptional);
    add(o + "zone", K::kZone), add(o + "threat", K::kFlag);
  }
  for (std::size_t i = 1; i <= n; ++i) {
    const std::string o = "trk" + std::to_string(i) + "_";
    add(o + "id", K::kInteger);
    for (const char* q : {"x_m", "y_m", "vx_mps", "vy_mps", "radius_m"}) add(o + q, K::kOptional);
  }
}

void TraceRecorder::Record(const engine::Simulation& sim) {
  const auto put = [&](double v) { values_.push_back(v); };
  put(sim.time_s());
  const engine::StateVector& x = sim.state();
  for (int i = 0; i < 12; ++i) put(i == engine::state::kYaw ? engine::WrapAngle(x[i]) : x[i]);
  for (int i = 0; i < 4; ++i) put(sim.allocation().rotor_speeds_radps[i]);
  const engine::VelocityCommand& c = sim.command();
  const engine::AttitudeSetpoint& sp = sim.setpoint();
  for (double v : {c.velocity_mps.x(), c.velocity_mps.y(), c.z_m, sp.roll_rad, sp.pitch_rad, sp.yaw_rad, sp.thrust_n}) put(v);
  const engine::VelocityLoopFlags& f = sim.velocity_flags();
  for (bool b : {f.accel_limited, f.tilt_limited, f.thrust_limited, sim.allocation().yaw_reduced,
                 sim.allocation().thrust_clipped}) {
    put(b ? 1.0 : 0.0);
  }
  for (std::size_t i = 0; i < sim.objects().size(); ++i) put(sim.rd_m(i));
  const std::vector<engine::Track>& tracks = sim.perception().tracks();
  put(static_cast<double>(sim.mode()));
  put(c.velocity_mps.norm());
  put(std::atan2(c.velocity_mps.y(), c.velocity_mps.x()));
  put(static_cast<double>(std::count_if(tracks.begin(), tracks.end(), [](const engine::Track& t) { return t.confirmed; })));
  // Fig. 7's quantities per object, from the track that holds it (none when untracked).
  const double none = std::numeric_limits<double>::quiet_NaN();
  for (const engine::ObjectView& v : sim.object_views()) {
    if (!v.tracked) {
      for (double cell : {none, none, none, static_cast<double>(engine::Zone::kOutside), 0.0}) put(cell);
      continue;
    }
    put(v.engagement.los_rate_radps), put(v.engagement.range_rate_mps), put(v.engagement.ttc_s);
    put(static_cast<double>(v.engagement.zone)), put(v.threat ? 1.0 : 0.0);
  }
  // Per object, the confirmed track that holds it (none when no track does).
  for (std::size_t i = 0; i < sim.objects().size(); ++i) {
    const int j = sim.TrackOf(i);
    if (j < 0) {
      for (double cell : {-1.0, none, none, none, none, none}) put(cell);
      continue;
    }
    const engine::Track& t = tracks[static_cast<std::size_t>(j)];
    for (double v :
         {static_cast<double>(t.id), t.position_m.x(), t.position_m.y(), t.velocity_mps.x(), t.velocity_mps.y(), t.radius_m}) {
      put(v);
    }
  }
  ++rows_;
}

std::string TraceRecorder::csv() const {
  std::string out;
  for (const TraceColumn& col : columns_) out += (out.empty() ? "" : ",") + col.name;
  out += '\n';
  char buf[32];
  const std::size_t n = columns_.size();
  for (std::size_t r = 0; r < rows_; ++r) {
    const double* row = &values_[r * n];
    for (std::size_t j = 0; j < n; ++j) {
      const double v = row[j];
      if (j == 0) {  // the time, to the microsecond
        out.append(buf, static_cast<std::size_t>(std::snprintf(buf, sizeof buf, "%.6f", v)));
        continue;
      }
      out += ',';
      switch (columns_[j].kind) {
        case TraceKind::kOptional:
          if (std::isnan(v)) break;
          [[fallthrough]];
        case TraceKind::kNumber:
          out.append(buf, static_cast<std::size_t>(std::snprintf(buf, sizeof buf, "%.9g", v)));
          break;
        case TraceKind::kInteger:
          if (v >= 0) out += std::to_string(static_cast<long long>(v));
          break;
        case TraceKind::kFlag:
          out += v != 0.0 ? '1' : '0';
          break;
        case TraceKind::kMode:
          out += engine::ToString(static_cast<engine::Mode>(static_cast<int>(v)));
          break;
        case TraceKind::kZone:
          out += engine::ToString(static_cast<engine::Zone>(static_cast<int>(v)));
          break;
      }
    }
    out += '\n';
  }
  return out;
}

RunMetrics RunReplay(const engine::Config& config, const std::function<void(const engine::Simulation&)>& observe) {
  const std::unique_ptr<engine::Avoider> avoider = avoiders::MakeAvoider(config.avoider.name, config);
  engine::Simulation sim(config, avoider.get());
  observe(sim);
  while (!sim.done()) {
    sim.Step();
    observe(sim);
  }
  return sim.metrics();
}

void TraceRecorder::Observe(const engine::Simulation& sim) {
  if (schedule_.Due(sim)) Record(sim);
}

RunMetrics RunReplay(const engine::Config& config, TraceRecorder* trace) {
  return RunReplay(config, [&](const engine::Simulation& sim) {
    if (trace) trace->Observe(sim);
  });
}

json ReplaySummaryJson(const engine::Config& config, const RunMetrics& m) {
  json objects = json::array();
  for (const engine::ObjectMetrics& o : m.objects) {
    objects.push_back({{"min_rd_m", NumberOrNull(o.min_rd_m)},
                       {"t_min_rd_s", o.t_min_rd_s},
                       {"collision", o.collided()},
                       {"first_collision_s", NumberOrNull(o.first_collision_s)},
                       {"first_threat_s", NumberOrNull(o.first_threat_s)},
                       {"perception",
                        {{"position_rmse_m", NumberOrNull(o.position_rmse_m())},
                         {"velocity_rmse_mps", NumberOrNull(o.velocity_rmse_mps())},
                         {"first_in_range_s", NumberOrNull(o.first_in_range_s)},
                         {"first_confirmed_s", NumberOrNull(o.first_confirmed_s)},
                         {"tracked_fraction", o.in_range_cycles > 0 ? json(static_cast<double>(o.tracked_cycles) /
                                                                           static_cast<double>(o.in_range_cycles))
                                                                    : json(nullptr)}}}});
  }
  const engine::SaturationCounts& s = m.saturation;
  json events = json::array();
  for (const engine::Event& e : m.events) {
    json ev = {{"t_s", e.t_s}, {"type", std::string(engine::ToString(e.type))}};
    if (e.type != engine::EventType::kMode) ev["object"] = e.object;
    if (e.type == engine::EventType::kZone || e.type == engine::EventType::kThreatOn ||
        e.type == engine::EventType::kThreatOff) {
      ev["zone"] = std::string(engine::ToString(e.zone));
    }
    ev["mode"] = std::string(engine::ToString(e.mode));
    events.push_back(ev);
  }
  const engine::AvoidanceMetrics& a = m.avoidance;
  const bool avoided = a.time_in_avoid_s > 0.0;
  const json avoidance = {
      {"interventions", a.interventions},
      {"mode_changes", a.mode_changes},
      {"first_trigger_s", NumberOrNull(a.first_trigger_s)},
      {"time_in_avoid_s", a.time_in_avoid_s},
      {"time_in_coast_s", a.time_in_coast_s},
      {"path_deviation_m", a.max_path_deviation_m},
      {"max_speed_in_avoid_mps", avoided ? json(a.max_speed_in_avoid_mps) : json(nullptr)},
      {"velocity_overshoot_mps", avoided ? json(a.max_speed_in_avoid_mps - config.avoider.r_max_mps) : json(nullptr)},
      {"solves", a.solves},
      {"held_commands", a.held_commands},
      {"solve_time_mean_us", a.solves > 0 ? json(a.solve_time_total_us / static_cast<double>(a.solves)) : json(nullptr)},
      {"solve_time_max_us", a.solves > 0 ? json(a.solve_time_max_us) : json(nullptr)},
      {"solver_evaluations", a.solver_evaluations},
      {"solver_stopped", a.solver_stopped},
      {"solver_fallbacks", a.solver_fallbacks},
      {"solver_statuses", SolverStatusesJson(a.solver_statuses)},
      {"events_dropped", a.events_dropped},
  };
  return {
      {"schema", "saa.replay"},
      {"version", 1},
      {"tool_version", runner::ToolVersion()},
      {"tool_commit", runner::ToolCommit()},
      {"avoider", config.avoider.name},
      {"perception", std::string(engine::ToString(config.perception.mode))},
      {"collision", m.collision()},
      {"first_collision_s", NumberOrNull(m.first_collision_s())},
      {"min_rd_m", NumberOrNull(m.min_rd_m)},
      {"max_speed_mps", m.max_speed_mps},
      {"t_max_speed_s", m.t_max_speed_s},
      {"max_tilt_deg", engine::RadToDeg(m.max_tilt_rad)},
      {"max_altitude_error_m", m.max_altitude_error_m},
      {"diverged", m.divergence != engine::Divergence::kNone},
      {"divergence", std::string(engine::ToString(m.divergence))},
      {"end_time_s", m.end_time_s},
      {"objects", objects},
      {"avoidance", avoidance},
      {"events", events},
      {"saturation",
       {{"velocity_updates", s.velocity_updates},
        {"accel_limited", s.accel_limited},
        {"tilt_limited", s.tilt_limited},
        {"thrust_limited", s.thrust_limited},
        {"attitude_updates", s.attitude_updates},
        {"mixer_yaw_reduced", s.mixer_yaw_reduced},
        {"mixer_thrust_clipped", s.mixer_thrust_clipped},
        {"mixer_roll_pitch_reduced", s.mixer_roll_pitch_reduced}}},
      // The run as a campaign would record it: its critical object, the evidence and its cause.
      {"record", runner::RecordToJson(ReplayRecord(config, m), {config.avoider.name})},
      {"config", engine::ConfigToJson(config)},
  };
}

runner::EncounterRecord ReplayRecord(const engine::Config& config, const RunMetrics& m) {
  return runner::RecordOf(config, m, config.sim.encounter, 0, sampler::kDefaultNearMissM);
}

std::string ReplaySummaryText(const engine::Config& config, const RunMetrics& m) {
  std::string out;
  char line[256];
  const auto add = [&](int n) { out.append(line, static_cast<std::size_t>(n)); };
  add(std::snprintf(line, sizeof line, "simulated %.3f s of %.3f s, dt %.3g ms, %zu object(s), avoider %s, %s perception\n",
                    m.end_time_s, config.scenario.duration_s, config.sim.dt_s * 1e3, m.objects.size(),
                    config.avoider.name.c_str(), std::string(engine::ToString(config.perception.mode)).c_str()));
  // The timeline: mode changes, threats and collisions (zone changes are in the JSON).
  for (const engine::Event& e : m.events) {
    if (e.type == engine::EventType::kZone) continue;
    if (e.type == engine::EventType::kMode) {
      add(std::snprintf(line, sizeof line, "  %8.3f s  mode %s\n", e.t_s, std::string(engine::ToString(e.mode)).c_str()));
    } else {
      add(std::snprintf(line, sizeof line, "  %8.3f s  %-10s object %d (zone %s)\n", e.t_s,
                        std::string(engine::ToString(e.type)).c_str(), e.object,
                        std::string(engine::ToString(e.zone)).c_str()));
    }
  }
  for (std::size_t i = 0; i < m.objects.size(); ++i) {
    const engine::ObjectMetrics& o = m.objects[i];
    add(std::snprintf(line, sizeof line, "  object %zu: min R_d %+8.3f m at t = %7.3f s", i + 1, o.min_rd_m,
                      o.t_min_rd_s));
    if (o.collided()) add(std::snprintf(line, sizeof line, "   COLLISION from t = %.3f s", o.first_collision_s));
    out += '\n';
    if (!std::isnan(o.first_in_range_s)) {
      add(std::snprintf(line, sizeof line,
                        "            %s: in range from %.3f s, confirmed track from %.3f s, position RMSE %.3f m, "
                        "velocity RMSE %.3f m/s, tracked %.0f%% of the time in range\n",
                        std::string(engine::ToString(config.perception.mode)).c_str(), o.first_in_range_s,
                        o.first_confirmed_s, o.position_rmse_m(), o.velocity_rmse_mps(),
                        100.0 * static_cast<double>(o.tracked_cycles) / static_cast<double>(o.in_range_cycles)));
    }
  }
  if (m.collision()) {
    add(std::snprintf(line, sizeof line, "collision: yes, first at t = %.3f s\n", m.first_collision_s()));
  } else {
    out += "collision: no\n";
  }
  const runner::EncounterRecord r = ReplayRecord(config, m);
  if (!r.cause.empty()) {  // why, as docs/failures.md's decision list decides
    const double contact = r.collision ? r.first_collision_s : r.object_closest_s;
    const auto at = [](double t) { return std::isnan(t) ? std::string("never") : Format("%.3f s", t); };
    out +=
        Format("why: %s%s%s%s, object %d%s\n", r.cause.c_str(), r.cause_detail.empty() ? "" : " (", r.cause_detail.c_str(),
               r.cause_detail.empty() ? "" : ")", r.object, r.object_class.empty() ? "" : (" (" + r.object_class + ")").c_str());
    if (r.object > 0) {
      out += Format("     in range %s, in view %s, first return %s, confirmed %s, alert %s, last confirmed %s;\n",
                    at(r.first_in_range_s).c_str(), at(r.first_in_view_s).c_str(), at(r.first_return_s).c_str(),
                    at(r.first_confirmed_s).c_str(), at(r.first_threat_s).c_str(), at(r.last_confirmed_s).c_str());
      out +=
          Format("     %s at %.3f s in %s from bearing %+.0f deg, %s; escape speed at the alert %s (r_max %.2f m/s)\n",
                 r.collision ? "contact" : "closest approach", contact, r.mode_at_contact.c_str(), r.bearing_at_contact_deg,
                 r.tracked_at_contact ? "tracked" : "not tracked",
                 std::isnan(r.escape_speed_mps) ? "-" : Format("%.2f m/s", r.escape_speed_mps).c_str(), config.avoider.r_max_mps);
    }
  }
  add(std::snprintf(line, sizeof line, "max horizontal speed: %.3f m/s at t = %.3f s; max tilt %.1f deg; max altitude error %.3f m\n",
                    m.max_speed_mps, m.t_max_speed_s, engine::RadToDeg(m.max_tilt_rad), m.max_altitude_error_m));
  if (m.avoidance.time_in_avoid_s > 0.0) {
    add(std::snprintf(line, sizeof line,
                      "avoidance: %lld intervention(s), %.3f s in AVOID, %.3f s in COAST, peak speed in AVOID %.3f m/s "
                      "(r_max %.2f), %lld solves, mean %.1f us, max %.1f us, %lld fallback(s)\n",
                      static_cast<long long>(m.avoidance.interventions), m.avoidance.time_in_avoid_s,
                      m.avoidance.time_in_coast_s, m.avoidance.max_speed_in_avoid_mps, config.avoider.r_max_mps,
                      static_cast<long long>(m.avoidance.solves),
                      m.avoidance.solves ? m.avoidance.solve_time_total_us / static_cast<double>(m.avoidance.solves) : 0.0,
                      m.avoidance.solve_time_max_us, static_cast<long long>(m.avoidance.solver_fallbacks)));
    if (!m.avoidance.solver_statuses.empty()) {
      out += "solver statuses:";
      for (const auto& [status, count] : m.avoidance.solver_statuses) {
        add(std::snprintf(line, sizeof line, " %s %lld", status.c_str(), static_cast<long long>(count)));
      }
      out += "\n";
    }
  }
  if (m.divergence != engine::Divergence::kNone) {
    add(std::snprintf(line, sizeof line, "DIVERGED at t = %.3f s: %s\n", m.end_time_s,
                      std::string(engine::ToString(m.divergence)).c_str()));
  }
  return out;
}

}  // namespace saa::reports
