#include "engine/config.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "engine/settings.h"

namespace saa::engine {

using nlohmann::json;
using nlohmann::ordered_json;
using namespace settings;

std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  std::iota(row.begin(), row.end(), std::size_t{0});
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

namespace {

// A loop running at rate_hz must fire on whole dynamics steps.
void CheckDividesDynamicsRate(SettingsReader& r, std::string_view key, double rate_hz, double dt_s) {
  const double steps = 1.0 / (rate_hz * dt_s);
  if (steps < 1.0 - 1e-9 || std::abs(steps - std::round(steps)) > 1e-6 * steps) {
    r.Fail(key, rate_hz, "must divide the dynamics rate 1/sim.dt_s = " + std::to_string(1.0 / dt_s) + " Hz into whole steps");
  }
}

SimConfig ReadSim(SettingsReader r) {
  SimConfig c;
  r.Number("dt_s", c.dt_s, {kMinDtS, 0.1, false, true},
           "fixed RK4 step; every loop rate must divide 1/dt_s");  // cost: 1/dt steps per simulated second
  r.Number("trace_rate_hz", c.trace_rate_hz, {0.0, kMaxTraceRateHz, true, false},
           "trace rows per simulated second (rounded to whole steps)");
  r.Number("max_attitude_deg", c.max_attitude_deg, OpenBetween(0.0, 180.0),
           "|roll| or |pitch| beyond this ends the run as diverged (counted, never a crash)");
  r.Unsigned("seed", c.seed, "campaign seed: with encounter, keys every random stream");
  r.Unsigned("encounter", c.encounter, "encounter index k: noise depends only on (seed, k)");
  r.Finish();
  return c;
}

VehicleParams ReadVehicle(SettingsReader r) {
  VehicleParams c;
  r.Number("mass_kg", c.mass_kg, Gt(0.0), "vehicle mass m");
  r.Number("arm_length_m", c.arm_length_m, Gt(0.0), "arm length L (centre to rotor)");
  r.Number("inertia_x_kgm2", c.inertia_x_kgm2, Gt(0.0), "roll inertia I_x");
  r.Number("inertia_y_kgm2", c.inertia_y_kgm2, Gt(0.0), "pitch inertia I_y");
  r.Number("inertia_z_kgm2", c.inertia_z_kgm2, Gt(0.0), "yaw inertia I_z");
  r.Number("rotor_inertia_kgm2", c.rotor_inertia_kgm2, Ge(0.0), "rotor inertia I_R (gyroscopic terms of Eq. 4)");
  r.Number("thrust_factor_ns2", c.thrust_factor_ns2, Gt(0.0), "thrust factor b: rotor thrust b ω²");
  r.Number("drag_factor_nms2", c.drag_factor_nms2, Gt(0.0), "drag factor d: rotor drag torque d ω²");
  r.Number("rotor_speed_min_radps", c.rotor_speed_min_radps, Ge(0.0),
           "lowest rotor speed the mixer may command; must be below hover √(mg/4b)");
  r.Number("rotor_speed_max_radps", c.rotor_speed_max_radps, Gt(0.0),
           "highest rotor speed (default 2 × hover: thrust/weight ≈ 4); must exceed hover");
  r.Number("gravity_mps2", c.gravity_mps2, Gt(0.0), "gravity g");
  r.Finish();
  const double hover = HoverRotorSpeed(c);
  if (c.rotor_speed_max_radps <= hover) {
    r.Fail("rotor_speed_max_radps", c.rotor_speed_max_radps,
           "must exceed the hover speed sqrt(m g / 4 b) = " + std::to_string(hover) + " rad/s");
  }
  if (c.rotor_speed_min_radps >= hover) {
    r.Fail("rotor_speed_min_radps", c.rotor_speed_min_radps,
           "must be below the hover speed sqrt(m g / 4 b) = " + std::to_string(hover) + " rad/s");
  }
  return c;
}

ControlConfig ReadControl(SettingsReader r, const SimConfig& sim) {
  ControlConfig c;
  r.Number("attitude_rate_hz", c.attitude_rate_hz, Gt(0.0), "attitude-loop rate (Eq. 7–8); must divide 1/dt_s");
  r.Number("velocity_rate_hz", c.velocity_rate_hz, Gt(0.0), "velocity-loop rate (Eq. 9–17); must divide 1/dt_s");
  r.Enum("attitude_frame", c.attitude_frame,
         {{"desired_yaw", AttitudeFrame::kDesiredYaw}, {"actual_yaw", AttitudeFrame::kActualYaw}},
         "yaw that Eq. 14 takes α, β from: the desired yaw (the paper) or the yaw actually flown");
  r.Number("k_roll", c.k_roll, Lt(0.0), "K₂ of Eq. 8 (roll rate feedback)");
  r.Number("k_pitch", c.k_pitch, Lt(0.0), "K₃ of Eq. 8 (pitch rate feedback)");
  r.Number("k_yaw", c.k_yaw, Lt(0.0), "K₄ of Eq. 8 (yaw rate feedback; kept soft: the OS4's yaw torque saturates)");
  r.Number("w_roll", c.w_roll, Gt(0.0), "w₂: roll u* = w (desired − actual); (K/2)² I_x/L puts a double pole at K/2");
  r.Number("w_pitch", c.w_pitch, Gt(0.0), "w₃: pitch, as w₂");
  r.Number("w_yaw", c.w_yaw, Gt(0.0), "w₄: yaw u* = w (desired − actual); (K/2)² I_z for a double pole");
  r.Number("k_vx", c.k_vx, Gt(0.0), "k₁ of Eq. 11 (north velocity gain)");
  r.Number("k_vy", c.k_vy, Gt(0.0), "k₂ of Eq. 11 (east velocity gain)");
  r.Number("k_z", c.k_z, Gt(0.0), "k₃ of Eq. 11 (altitude gain)");
  r.Number("k_vz", c.k_vz, Gt(0.0), "k₄ of Eq. 11 (vertical velocity gain)");
  r.Number("max_tilt_deg", c.max_tilt_deg, OpenBetween(0.0, 60.0), "bounds the desired tilt and |ũ₁, ũ₂| ≤ g tan φ_max");
  r.Number("thrust_min_ratio", c.thrust_min_ratio, OpenBetween(0.0, 1.0), "least commanded thrust, as a share of m g");
  r.Number("thrust_max_ratio", c.thrust_max_ratio, Gt(1.0), "largest commanded thrust, as a multiple of m g");
  r.Number("yaw_hold_speed_mps", c.yaw_hold_speed_mps, Ge(0.0),
           "below this commanded speed the desired yaw is held (Eq. 12 is undefined at rest)");
  r.Finish();
  CheckDividesDynamicsRate(r, "attitude_rate_hz", c.attitude_rate_hz, sim.dt_s);
  CheckDividesDynamicsRate(r, "velocity_rate_hz", c.velocity_rate_hz, sim.dt_s);
  return c;
}

ObjectConfig ReadObject(SettingsReader r) {
  ObjectConfig c;
  r.Vec2("position_m", c.position_m, "start position (x north, y east)");
  r.Vec2("velocity_mps", c.velocity_mps, "velocity at the start; static obstacles have [0, 0]");
  r.Number("radius_m", c.radius_m, Gt(0.0), "radius λ of the vertical cylinder");
  r.Number("turn_rate_deg_s", c.turn_rate_deg_s, Between(-360.0, 360.0),
           "constant turn rate (positive: clockwise seen from above)");
  r.Number("acceleration_mps2", c.acceleration_mps2, Between(-20.0, 20.0), "constant along-track acceleration");
  r.String("label", c.label, kMaxLabelLength,
           "what the object is (\"car\", \"static\", …), for reports; no effect on the flight");
  r.Finish();
  return c;
}

PilotConfig ReadPilot(SettingsReader r) {
  PilotConfig c;
  r.Enum("model", c.model, {{"constant", PilotModel::kConstant}, {"schedule", PilotModel::kSchedule}},
         "\"constant\": one command for the whole flight; \"schedule\": steps in time order");
  if (c.model == PilotModel::kConstant) {
    r.Vec2("velocity_mps", c.velocity_mps, "the command, for model \"constant\"");
  } else {
    r.Document("steps", "array", json::array(), "the schedule, for model \"schedule\": [{t_s, velocity_mps}, …]", Any(),
               "object");
    const json* steps = r.Find("steps");
    if (!steps) r.Fail("steps", json(json::value_t::discarded), "required when model is \"schedule\"");
    if (!steps->is_array() || steps->empty()) r.Fail("steps", *steps, "must be a non-empty array");
    if (steps->size() > kMaxPilotSteps) {
      FailAt(r.file(), r.Pointer("steps"), json(json::value_t::discarded),
             "holds " + std::to_string(steps->size()) + " steps; at most " + std::to_string(kMaxPilotSteps) + " are allowed");
    }
    c.steps.clear();
    for (std::size_t i = 0; i < steps->size(); ++i) {
      SettingsReader s((*steps)[i], r.file(), r.Pointer("steps") + "/" + std::to_string(i));
      PilotStep step;
      s.Number("t_s", step.t_s, Ge(0.0), "when this step's command starts (at rest before the first step)");
      s.Vec2("velocity_mps", step.velocity_mps, "the command from t_s on");
      s.Finish();
      if (!c.steps.empty() && step.t_s < c.steps.back().t_s) {
        FailAt(r.file(), s.Pointer("t_s"), step.t_s, "must not be earlier than the previous step's t_s");
      }
      c.steps.push_back(step);
    }
  }
  r.String("label", c.label, kMaxLabelLength, "what kind of pilot (\"careless\", …), for reports; no effect on the flight");
  r.Finish();
  return c;
}

ScenarioConfig ReadScenario(SettingsReader r) {
  ScenarioConfig c;
  r.Number("duration_s", c.duration_s, {0.0, kMaxDurationS, true, false}, "simulated time of one run");
  {
    SettingsReader u = r.Child("uav", "the UAV's initial state (level, body rates zero)");
    u.Vec2("position_m", c.uav.position_m, "start position (x north, y east)");
    u.Number("altitude_m", c.uav.altitude_m, Gt(0.0), "held altitude above ground (z_d = −altitude_m)");
    u.Vec2("velocity_mps", c.uav.velocity_mps, "velocity at the start");
    u.OptionalNumber("yaw_deg", c.uav.yaw_deg, Between(-360.0, 360.0),
                     "initial heading; null: along the initial velocity, else along the pilot's first command, else north");
    u.Finish();
  }
  c.pilot = ReadPilot(r.Child("pilot", "the remote pilot's horizontal velocity command"));
  if (KeyRecorder::Current()) {
    json objects = json::array();
    for (const ObjectConfig& o : c.objects) {
      objects.push_back({{"position_m", {o.position_m.x(), o.position_m.y()}},
                         {"velocity_mps", {o.velocity_mps.x(), o.velocity_mps.y()}},
                         {"radius_m", o.radius_m},
                         {"turn_rate_deg_s", o.turn_rate_deg_s},
                         {"acceleration_mps2", o.acceleration_mps2}});
    }
    r.Document("objects", "array", objects, "the objects: vertical cylinders of infinite height (default: the paper's two)",
               Any(), "object");
  }
  if (const json* objects = r.Find("objects")) {
    if (!objects->is_array()) r.Fail("objects", *objects, "must be an array");
    if (objects->size() > kMaxObjects) {
      FailAt(r.file(), r.Pointer("objects"), json(json::value_t::discarded),
             "holds " + std::to_string(objects->size()) + " objects; at most " + std::to_string(kMaxObjects) + " are allowed");
    }
    c.objects.clear();
    for (std::size_t i = 0; i < objects->size(); ++i) {
      c.objects.push_back(ReadObject(SettingsReader((*objects)[i], r.file(), r.Pointer("objects") + "/" + std::to_string(i))));
    }
  }
  r.Finish();
  return c;
}

ZonesConfig ReadZones(SettingsReader r) {
  ZonesConfig c;
  r.Number("gamma4_m", c.gamma4_m, Gt(0.0),
           "γ4: zone Ω and the collision radius (Eq. 18–21: from the UAV's centre to an object's periphery)");
  r.Number("gamma3_m", c.gamma3_m, Gt(0.0), "γ3: zone A; must exceed γ4");
  r.Number("gamma2_m", c.gamma2_m, Gt(0.0), "γ2: zone C; must exceed γ3");
  r.Number("gamma1_m", c.gamma1_m, Gt(0.0), "γ1: zone D; at least γ2");
  r.Number("ttc_threshold_s", c.ttc_threshold_s, Gt(0.0), "τ: a track in C is a threat when its TTC is below this");
  r.Finish();
  // docs/model.md, "Emergency evaluation": 0 < γ4 < γ3 < γ2 ≤ γ1.
  if (!(c.gamma3_m > c.gamma4_m)) r.Fail("gamma3_m", c.gamma3_m, "must be > gamma4_m = " + json(c.gamma4_m).dump());
  if (!(c.gamma2_m > c.gamma3_m)) r.Fail("gamma2_m", c.gamma2_m, "must be > gamma3_m = " + json(c.gamma3_m).dump());
  if (!(c.gamma1_m >= c.gamma2_m)) r.Fail("gamma1_m", c.gamma1_m, "must be >= gamma2_m = " + json(c.gamma2_m).dump());
  return c;
}

PerceptionConfig ReadPerception(SettingsReader r, const SimConfig& sim) {
  PerceptionConfig c;
  r.Enum("mode", c.mode, {{"lidar", PerceptionMode::kLidar}, {"ground_truth", PerceptionMode::kGroundTruth}},
         "\"lidar\": scans → detections → tracks; \"ground_truth\": exact object states as confirmed tracks");
  {
    SettingsReader l = r.Child("lidar", "the simulated 2D LIDAR (Hokuyo UTM-30LX)");
    LidarConfig& x = c.lidar;
    l.Number("fov_deg", x.fov_deg, {0.0, 360.0, true, true}, "field of view, centred on the nose");
    l.Number("resolution_deg", x.resolution_deg, {kMinLidarResolutionDeg, 10.0, false, true},
             "angle between beams (0.25°: 1081 beams over 270°)");  // cost: beams per scan
    l.Number("range_min_m", x.range_min_m, Ge(0.0), "nearest range returned");
    l.Number("range_max_m", x.range_max_m, Gt(0.0), "farthest range returned");
    l.Number("rate_hz", x.rate_hz, {0.0, kMaxLidarRateHz, true, false}, "scans per second; must divide 1/dt_s");
    l.Number("noise_sigma_near_m", x.noise_sigma_near_m, Ge(0.0), "Gaussian range noise σ below noise_near_limit_m");
    l.Number("noise_sigma_far_m", x.noise_sigma_far_m, Ge(0.0), "Gaussian range noise σ from noise_near_limit_m on");
    l.Number("noise_near_limit_m", x.noise_near_limit_m, Ge(0.0), "range where the noise changes from near to far");
    l.Number("dropout_probability", x.dropout_probability, {0.0, 1.0, false, true},
             "chance that a beam that hits returns nothing");
    l.Finish();
    if (!(x.range_max_m > x.range_min_m)) l.Fail("range_max_m", x.range_max_m, "must be > range_min_m");
    CheckDividesDynamicsRate(l, "rate_hz", x.rate_hz, sim.dt_s);
  }
  {
    SettingsReader d = r.Child("detection", "clustering and circle fitting of each scan");
    DetectionConfig& x = c.detection;
    d.Number("breakpoint_lambda_deg", x.breakpoint_lambda_deg, OpenBetween(0.0, 90.0),
             "λ of the adaptive breakpoint detector (Borges & Aldon)");
    d.Number("breakpoint_sigma_m", x.breakpoint_sigma_m, Ge(0.0), "σ of the adaptive breakpoint detector");
    d.Integer("max_gap_beams", x.max_gap_beams, Between(0, 100), "missing returns a cluster may bridge");
    d.Integer("min_points", x.min_points, Between(1, 1000), "smaller clusters are dropped");
    d.Integer("min_fit_points", x.min_fit_points, Between(3, 1000),
              "smaller clusters are not circle-fitted (their centre is placed one radius behind the surface)");
    d.Number("max_radius_m", x.max_radius_m, Gt(0.0), "larger fits are rejected as degenerate");
    d.Number("default_radius_m", x.default_radius_m, Gt(0.0), "radius assumed for clusters too small to fit");
    d.Number("fit_sigma_floor_m", x.fit_sigma_floor_m, Gt(0.0), "lower bound of the σ behind a fit's covariance");
    d.Finish();
  }
  {
    SettingsReader t = r.Child("tracking", "one constant-velocity Kalman filter per object");
    TrackingConfig& x = c.tracking;
    t.Number("process_noise_psd_m2ps3", x.process_noise_psd_m2ps3, Ge(0.0),
             "q of the constant-velocity model's white-noise acceleration");
    t.Number("measurement_sigma_m", x.measurement_sigma_m, Gt(0.0), "added to every detection's own covariance (model error)");
    t.Number("radius_sigma_ratio", x.radius_sigma_ratio, Gt(0.0), "σ of a known radius, as a fraction, for unfitted detections");
    t.Number("init_velocity_sigma_mps", x.init_velocity_sigma_mps, Gt(0.0), "a new track's velocity: 0 ± this");
    t.Number("gate_chi2", x.gate_chi2, Gt(0.0), "Mahalanobis association gate (13.8: χ²₂ at 99.9 %)");
    t.Integer("confirm_hits", x.confirm_hits, Between(1, 31), "M of M-of-N confirmation");
    t.Integer("confirm_window", x.confirm_window, Between(1, 31), "N of M-of-N confirmation");
    t.Number("memory_s", x.memory_s, Ge(0.0), "blind-zone memory: a confirmed track without detections is predicted this long");
    t.Number("radius_smoothing", x.radius_smoothing, {0.0, 1.0, true, false},
             "weight of a new radius in its exponential smoothing");
    t.Integer("max_tracks", x.max_tracks, Between(1, 1000), "most tracks held at once");
    t.Finish();
    if (x.confirm_hits > x.confirm_window) t.Fail("confirm_hits", x.confirm_hits, "must be <= confirm_window");
  }
  r.Finish();
  return c;
}

ordered_json Vec2Json(const Eigen::Vector2d& v) { return {v.x(), v.y()}; }

ordered_json AvoiderJson(const AvoiderSelection& a) {
  ordered_json out = {{"name", a.name}, {"r_max_mps", a.r_max_mps}};
  for (const auto& [key, value] : a.sections.items()) out[key] = ordered_json::parse(value.dump());
  return out;
}

}  // namespace

Config ConfigFromJson(const json& j, const std::string& file) {
  SettingsReader r(j, file, "");
  Config c;
  // Free text, allowed at the top level only.
  r.Document("description", "string", "", "free text, allowed at the top level only");
  if (const json* d = r.Find("description"); d && !d->is_string()) r.Fail("description", *d, "must be a string");
  r.Document("encounter_model", "provenance", json(json::value_t::discarded),
             "where a sampled encounter came from, as saa sample writes it (campaign hash, seed, encounter, log p(x), x); "
             "a record only: the simulation does not read it");
  if (const json* m = r.Find("encounter_model"); m && !m->is_object()) r.Fail("encounter_model", *m, "must be an object");
  c.sim = ReadSim(r.Child("sim", "simulation loop"));
  c.vehicle = ReadVehicle(r.Child("vehicle", "the quadrotor (Bouabdallah & Siegwart's OS4, ICRA 2005)"));
  c.control = ReadControl(r.Child("control", "the paper's Section IV controller with the limits every flight controller has (docs/model.md)"), c.sim);
  c.scenario = ReadScenario(r.Child("scenario", "the encounter: UAV, pilot, objects, duration"));
  c.zones = ReadZones(r.Child("zones", "the safety zones of Eq. 18–21"));
  c.perception = ReadPerception(r.Child("perception", "sensing and tracking (Section V-A)"), c.sim);
  {
    SettingsReader e = r.Child("evaluation", "the emergency evaluation (Eq. 18–22)");
    e.Number("rate_hz", c.evaluation.rate_hz, Ge(0.0),
             "evaluations per second; 0: every LIDAR scan (lidar) or every velocity-loop step (ground truth)");
    e.Enum("ttc", c.evaluation.ttc, {{"paper", TtcModel::kPaper}, {"first_contact", TtcModel::kFirstContact}},
           "\"paper\": TTC = R_d/(−Ṙ) when Ṙ < 0; \"first_contact\": exact first touch of the γ4 + λ circles at constant "
           "velocities");
    e.Number("alert_persistence_s", c.evaluation.alert_persistence_s, Ge(0.0),
             "hold a threat at least this long (DAIDALUS-style; 0: off)");
    e.Finish();
    if (c.evaluation.rate_hz > 0.0) CheckDividesDynamicsRate(e, "rate_hz", c.evaluation.rate_hz, c.sim.dt_s);
  }
  {
    SettingsReader u = r.Child("supervisor", "who flies: PILOT, AVOID, COAST");
    u.Enum("handback", c.supervisor.handback, {{"pilot", Handback::kPilot}, {"hover", Handback::kHover}},
           "once no object is within D: \"pilot\" hands back at once (the paper); \"hover\" brakes to hover for handback_hover_s "
           "first");
    u.Number("handback_hover_s", c.supervisor.handback_hover_s, Ge(0.0), "how long \"hover\" hand-back brakes");
    u.Finish();
  }
  {
    SettingsReader a = r.Child("avoider", "which avoider flies in AVOID, and each avoider's settings");
    a.Document("name", "avoider", c.avoider.name, "the avoider that flies in AVOID (--avoider overrides)");
    if (const json* name = a.Find("name")) {
      if (!name->is_string() || name->get_ref<const std::string&>().empty()) a.Fail("name", *name, "must be an avoider name");
      c.avoider.name = name->get<std::string>();
    }
    a.Number("r_max_mps", c.avoider.r_max_mps, Gt(0.0), "r_max: the maximum desirable speed (the paper's)");
    // Per-avoider sections: objects, checked by the avoiders module.
    if (const json* section = j.is_object() && j.contains("avoider") ? &j["avoider"] : nullptr) {
      for (const auto& [key, value] : section->items()) {
        if (key == "name" || key == "r_max_mps") continue;
        a.Find(key);
        if (!value.is_object()) a.Fail(key, value, "must be an object (the settings of avoider \"" + key + "\")");
        c.avoider.sections[key] = value;
      }
    }
    a.Finish();
  }
  r.Finish();
  return c;
}

json ReadConfigJson(const std::string& path) { return ReadJsonFile(path); }

Config LoadConfig(const std::string& path) { return ConfigFromJson(ReadConfigJson(path), path); }

ordered_json ConfigToJson(const Config& c) {
  ordered_json pilot = {{"model", c.scenario.pilot.model == PilotModel::kConstant ? "constant" : "schedule"}};
  if (c.scenario.pilot.model == PilotModel::kConstant) {
    pilot["velocity_mps"] = Vec2Json(c.scenario.pilot.velocity_mps);
  } else {
    pilot["steps"] = ordered_json::array();
    for (const PilotStep& s : c.scenario.pilot.steps) {
      pilot["steps"].push_back({{"t_s", s.t_s}, {"velocity_mps", Vec2Json(s.velocity_mps)}});
    }
  }
  ordered_json objects = ordered_json::array();
  for (const ObjectConfig& o : c.scenario.objects) {
    objects.push_back({{"position_m", Vec2Json(o.position_m)},
                       {"velocity_mps", Vec2Json(o.velocity_mps)},
                       {"radius_m", o.radius_m},
                       {"turn_rate_deg_s", o.turn_rate_deg_s},
                       {"acceleration_mps2", o.acceleration_mps2}});
    if (!o.label.empty()) objects.back()["label"] = o.label;
  }
  if (!c.scenario.pilot.label.empty()) pilot["label"] = c.scenario.pilot.label;
  const VehicleParams& v = c.vehicle;
  const ControlConfig& k = c.control;
  const PerceptionConfig& p = c.perception;
  const LidarConfig& l = p.lidar;
  const DetectionConfig& d = p.detection;
  const TrackingConfig& t = p.tracking;
  return {
      {"sim",
       {{"dt_s", c.sim.dt_s},
        {"trace_rate_hz", c.sim.trace_rate_hz},
        {"max_attitude_deg", c.sim.max_attitude_deg},
        {"seed", c.sim.seed},
        {"encounter", c.sim.encounter}}},
      {"vehicle",
       {{"mass_kg", v.mass_kg},
        {"arm_length_m", v.arm_length_m},
        {"inertia_x_kgm2", v.inertia_x_kgm2},
        {"inertia_y_kgm2", v.inertia_y_kgm2},
        {"inertia_z_kgm2", v.inertia_z_kgm2},
        {"rotor_inertia_kgm2", v.rotor_inertia_kgm2},
        {"thrust_factor_ns2", v.thrust_factor_ns2},
        {"drag_factor_nms2", v.drag_factor_nms2},
        {"rotor_speed_min_radps", v.rotor_speed_min_radps},
        {"rotor_speed_max_radps", v.rotor_speed_max_radps},
        {"gravity_mps2", v.gravity_mps2}}},
      {"control",
       {{"attitude_rate_hz", k.attitude_rate_hz},
        {"velocity_rate_hz", k.velocity_rate_hz},
        {"attitude_frame", std::string(ToString(k.attitude_frame))},
        {"k_roll", k.k_roll},
        {"k_pitch", k.k_pitch},
        {"k_yaw", k.k_yaw},
        {"w_roll", k.w_roll},
        {"w_pitch", k.w_pitch},
        {"w_yaw", k.w_yaw},
        {"k_vx", k.k_vx},
        {"k_vy", k.k_vy},
        {"k_z", k.k_z},
        {"k_vz", k.k_vz},
        {"max_tilt_deg", k.max_tilt_deg},
        {"thrust_min_ratio", k.thrust_min_ratio},
        {"thrust_max_ratio", k.thrust_max_ratio},
        {"yaw_hold_speed_mps", k.yaw_hold_speed_mps}}},
      {"scenario",
       {{"duration_s", c.scenario.duration_s},
        {"uav",
         {{"position_m", Vec2Json(c.scenario.uav.position_m)},
          {"altitude_m", c.scenario.uav.altitude_m},
          {"velocity_mps", Vec2Json(c.scenario.uav.velocity_mps)},
          {"yaw_deg", c.scenario.uav.yaw_deg ? ordered_json(*c.scenario.uav.yaw_deg) : ordered_json(nullptr)}}},
        {"pilot", pilot},
        {"objects", objects}}},
      {"zones",
       {{"gamma4_m", c.zones.gamma4_m},
        {"gamma3_m", c.zones.gamma3_m},
        {"gamma2_m", c.zones.gamma2_m},
        {"gamma1_m", c.zones.gamma1_m},
        {"ttc_threshold_s", c.zones.ttc_threshold_s}}},
      {"evaluation",
       {{"rate_hz", c.evaluation.rate_hz},
        {"ttc", std::string(ToString(c.evaluation.ttc))},
        {"alert_persistence_s", c.evaluation.alert_persistence_s}}},
      {"supervisor",
       {{"handback", c.supervisor.handback == Handback::kPilot ? "pilot" : "hover"},
        {"handback_hover_s", c.supervisor.handback_hover_s}}},
      {"avoider", AvoiderJson(c.avoider)},
      {"perception",
       {{"mode", std::string(ToString(p.mode))},
        {"lidar",
         {{"fov_deg", l.fov_deg},
          {"resolution_deg", l.resolution_deg},
          {"range_min_m", l.range_min_m},
          {"range_max_m", l.range_max_m},
          {"rate_hz", l.rate_hz},
          {"noise_sigma_near_m", l.noise_sigma_near_m},
          {"noise_sigma_far_m", l.noise_sigma_far_m},
          {"noise_near_limit_m", l.noise_near_limit_m},
          {"dropout_probability", l.dropout_probability}}},
        {"detection",
         {{"breakpoint_lambda_deg", d.breakpoint_lambda_deg},
          {"breakpoint_sigma_m", d.breakpoint_sigma_m},
          {"max_gap_beams", d.max_gap_beams},
          {"min_points", d.min_points},
          {"min_fit_points", d.min_fit_points},
          {"max_radius_m", d.max_radius_m},
          {"default_radius_m", d.default_radius_m},
          {"fit_sigma_floor_m", d.fit_sigma_floor_m}}},
        {"tracking",
         {{"process_noise_psd_m2ps3", t.process_noise_psd_m2ps3},
          {"measurement_sigma_m", t.measurement_sigma_m},
          {"radius_sigma_ratio", t.radius_sigma_ratio},
          {"init_velocity_sigma_mps", t.init_velocity_sigma_mps},
          {"gate_chi2", t.gate_chi2},
          {"confirm_hits", t.confirm_hits},
          {"confirm_window", t.confirm_window},
          {"memory_s", t.memory_s},
          {"radius_smoothing", t.radius_smoothing},
          {"max_tracks", t.max_tracks}}}}},
  };
}

}  // namespace saa::engine
