#include "pages/flight.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "engine/angles.h"
#include "engine/world.h"
#include "reports/replay.h"

namespace saa::pages {
namespace {

using json = nlohmann::ordered_json;
using engine::EventType;

constexpr double kDeg = 180.0 / std::numbers::pi;
constexpr int kRingPoints = 96;

// Positions and velocities to 0.1 mm (mm/s): the plots need no more, and the page is smaller.
// R_d and TTC keep every bit, so that the plotted minimum is the reported one exactly.
double Short(double v) { return std::round(v * 1e4) / 1e4; }
json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string ObjectName(const Flight& f, std::size_t i) {
  const engine::ObjectConfig& o = f.config.scenario.objects[i];
  const bool at_rest = o.velocity_mps.squaredNorm() == 0.0 && o.acceleration_mps2 <= 0.0;
  return "object " + std::to_string(i + 1) + (at_rest ? " (static)" : "");
}

FlightSample Sample(const engine::Simulation& sim) {
  FlightSample s;
  s.t_s = sim.time_s();
  const engine::StateVector& x = sim.state();
  s.x_m = x[engine::state::kX];
  s.y_m = x[engine::state::kY];
  s.vx_mps = x[engine::state::kVx];
  s.vy_mps = x[engine::state::kVy];
  s.yaw_rad = engine::WrapAngle(x[engine::state::kYaw]);
  s.cmd_vx_mps = sim.command().velocity_mps.x();
  s.cmd_vy_mps = sim.command().velocity_mps.y();
  s.mode = sim.mode();
  const std::vector<engine::Track>& tracks = sim.perception().tracks();
  s.objects.resize(sim.objects().size());
  for (std::size_t i = 0; i < sim.objects().size(); ++i) {
    ObjectSample& o = s.objects[i];
    o.x_m = sim.objects()[i].center_m.x();
    o.y_m = sim.objects()[i].center_m.y();
    o.rd_m = sim.rd_m(i);
    const engine::ObjectView& v = sim.object_views()[i];
    o.tracked = v.tracked;
    o.ttc_s = v.engagement.ttc_s;
    o.threat = v.threat;
    const int j = sim.TrackOf(i);
    if (j >= 0) {
      o.has_track = true;
      o.track_x_m = tracks[static_cast<std::size_t>(j)].position_m.x();
      o.track_y_m = tracks[static_cast<std::size_t>(j)].position_m.y();
    }
  }
  return s;
}

// A circle of radius r around (x, y): drawn as a symbol whose size the spec sets from r.
void AddCircle(json& rows, int instant, const std::string& ring, const std::string& kind, double x, double y, double r) {
  rows.push_back({{"instant", instant}, {"ring", ring}, {"kind", kind}, {"x", Short(x)}, {"y", Short(y)}, {"r", r}});
}

// A sector from the UAV: centre, the arc from `from` to `to` (radians, world), back to centre.
void AddSector(json& rows, int instant, const std::string& ring, const std::string& kind, double x, double y, double r,
               double from, double to) {
  int k = 0;
  rows.push_back({{"instant", instant}, {"ring", ring}, {"kind", kind}, {"k", k++}, {"x", Short(x)}, {"y", Short(y)}});
  const int n = std::max(2, static_cast<int>(std::ceil((to - from) / (2.0 * std::numbers::pi) * kRingPoints)));
  for (int i = 0; i <= n; ++i) {
    const double a = from + (to - from) * i / n;
    rows.push_back({{"instant", instant}, {"ring", ring}, {"kind", kind}, {"k", k++},
                    {"x", Short(x + r * std::cos(a))}, {"y", Short(y + r * std::sin(a))}});
  }
  rows.push_back({{"instant", instant}, {"ring", ring}, {"kind", kind}, {"k", k}, {"x", Short(x)}, {"y", Short(y)}});
}

const FlightSample& SampleAt(const Flight& f, double t_s) {
  const auto it = std::lower_bound(f.samples.begin(), f.samples.end(), t_s,
                                   [](const FlightSample& s, double t) { return s.t_s < t; });
  if (it == f.samples.end()) return f.samples.back();
  if (it != f.samples.begin() && std::abs(std::prev(it)->t_s - t_s) < std::abs(it->t_s - t_s)) return *std::prev(it);
  return *it;
}

json Field(const std::string& field, const std::string& type, const json& title) {
  return {{"field", field}, {"type", type}, {"title", title}};
}

json Data(const std::string& name) { return {{"name", name}}; }

// Fixed colours: the supervisor's modes (as in every figure of the page) and the objects.
json ModeScale() {
  return {{"domain", {"PILOT", "AVOID", "COAST"}}, {"range", {"#333333", "#d62728", "#1f77b4"}}};
}
// Line styles of what the top-down view draws at an instant: zones dashed, the blind sector dotted.
json KindDashes() {
  return {{"domain", {"zone", "object", "fov", "blind"}}, {"range", {{4, 3}, {1, 0}, {1, 0}, {2, 2}}}};
}
json ObjectScale(const Flight& f) {
  json domain = json::array();
  for (std::size_t i = 0; i < f.config.scenario.objects.size(); ++i) domain.push_back(ObjectName(f, i));
  return {{"domain", domain}, {"scheme", "dark2"}};
}

// A time-series panel's hover read-out: the nearest sample's values in a tooltip, and a rule.
// Interactive only (a rule per sample, drawn when the pointer is near it): a static figure
// keeps one (pages/page.h, kInteractiveOnly).
json HoverLayers(const std::string& data, const std::string& param, const json& tooltip) {
  return json::array({
      {{kInteractiveOnly, true},
       {"data", Data(data)},
       {"params", {{{"name", param}, {"select", {{"type", "point"}, {"encodings", {"x"}}, {"nearest", true},
                                                  {"on", "pointerover"}, {"clear", "pointerout"}}}}}},
       {"mark", {{"type", "rule"}, {"color", "#888"}}},
       {"encoding", {{"x", Field("t", "quantitative", "t (s)")},
                     {"opacity", {{"condition", {{"param", param}, {"empty", false}, {"value", 0.7}}}, {"value", 0}}},
                     {"tooltip", tooltip}}}},
  });
}

json TimeAxis(double end_s, bool labels) {
  json x = Field("t", "quantitative", "t (s)");
  x["scale"] = {{"domain", {0.0, end_s}}, {"nice", false}};
  if (!labels) x["axis"] = {{"title", nullptr}, {"labels", false}};
  return x;
}

json ModeBands(const std::string& id, double end_s) {
  json x = Field("t0", "quantitative", "t (s)");
  x["scale"] = {{"domain", {0.0, end_s}}, {"nice", false}};
  return {{"data", Data(id + "_modes")},
          {"mark", {{"type", "rect"}, {"opacity", 0.12}}},
          {"encoding", {{"x", x}, {"x2", {{"field", "t1"}}},
                        {"color", {{"field", "mode"}, {"type", "nominal"}, {"scale", ModeScale()}, {"legend", nullptr}}}}}};
}

}  // namespace

Flight FlyAndRecord(const engine::Config& config, double sample_rate_hz,
                    const std::function<void(const engine::Simulation&)>& also) {
  Flight f;
  f.config = config;
  const reports::SampleSchedule schedule(sample_rate_hz, config.sim.dt_s);
  const std::size_t n = config.scenario.objects.size();
  std::vector<double> best(n, std::numeric_limits<double>::infinity());
  std::vector<FlightSample> closest(n);
  std::size_t events = 0;
  // An event is logged during a step at the step's start time: the state observed after the
  // step before. So the last observed sample is kept, to be recorded when an event names it.
  FlightSample previous;
  bool previous_recorded = true;
  f.metrics = reports::RunReplay(config, [&](const engine::Simulation& sim) {
    if (also) also(sim);
    FlightSample s = Sample(sim);
    bool due = schedule.Due(sim);
    const std::vector<engine::Event>& log = sim.metrics().events;
    for (; events < log.size(); ++events) {
      if (log[events].t_s == previous.t_s && !previous_recorded) {
        f.samples.push_back(previous);
        previous_recorded = true;
      }
      due = due || log[events].t_s == s.t_s;
    }
    for (std::size_t i = 0; i < n; ++i) {
      if (const double rd = sim.rd_m(i); rd < best[i]) best[i] = rd, closest[i] = s;
    }
    if (due) f.samples.push_back(s);
    previous = std::move(s);
    previous_recorded = due;
  });
  // Each object's closest approach joins the samples where it is not one already.
  for (const FlightSample& c : closest) {
    if (c.objects.empty()) continue;
    const auto it = std::lower_bound(f.samples.begin(), f.samples.end(), c.t_s,
                                     [](const FlightSample& s, double t) { return s.t_s < t; });
    if (it == f.samples.end() || it->t_s != c.t_s) f.samples.insert(it, c);
  }
  return f;
}

std::vector<Instant> FlightInstants(const Flight& f, std::size_t max_mode_changes) {
  std::vector<Instant> out;
  std::size_t modes = 0;
  std::vector<bool> threatened(f.metrics.objects.size(), false), collided(f.metrics.objects.size(), false);
  for (const engine::Event& e : f.metrics.events) {
    const std::size_t i = static_cast<std::size_t>(std::max(e.object, 1) - 1);
    if (e.type == EventType::kMode && modes < max_mode_changes) {
      ++modes;
      out.push_back({e.t_s, std::string(engine::ToString(e.mode))});
    } else if (e.type == EventType::kThreatOn && i < threatened.size() && !threatened[i]) {
      threatened[i] = true;
      out.push_back({e.t_s, "first threat, object " + std::to_string(e.object)});
    } else if (e.type == EventType::kCollision && i < collided.size() && !collided[i]) {
      collided[i] = true;
      out.push_back({e.t_s, "collision, object " + std::to_string(e.object)});
    }
  }
  for (std::size_t i = 0; i < f.metrics.objects.size(); ++i) {
    if (std::isfinite(f.metrics.objects[i].min_rd_m)) {
      out.push_back({f.metrics.objects[i].t_min_rd_s, "closest approach, object " + std::to_string(i + 1)});
    }
  }
  std::stable_sort(out.begin(), out.end(), [](const Instant& a, const Instant& b) { return a.t_s < b.t_s; });
  if (out.empty()) out.push_back({0.0, "start"});
  return out;
}

json FlightDatasets(const Flight& f, const std::string& id) {
  const std::size_t n = f.config.scenario.objects.size();
  json uav = json::array(), path = json::array(), objects = json::array();
  int seg = 0;
  for (std::size_t k = 0; k < f.samples.size(); ++k) {
    const FlightSample& s = f.samples[k];
    const std::string mode(engine::ToString(s.mode));
    uav.push_back({{"t", s.t_s}, {"x", Short(s.x_m)}, {"y", Short(s.y_m)}, {"vx", Short(s.vx_mps)}, {"vy", Short(s.vy_mps)},
                   {"speed", Short(std::hypot(s.vx_mps, s.vy_mps))}, {"cmd_vx", Short(s.cmd_vx_mps)},
                   {"cmd_vy", Short(s.cmd_vy_mps)}, {"cmd_speed", Short(std::hypot(s.cmd_vx_mps, s.cmd_vy_mps))},
                   {"yaw_deg", Short(s.yaw_rad * kDeg)},
                   {"cmd_heading_deg", Short(std::atan2(s.cmd_vy_mps, s.cmd_vx_mps) * kDeg)}, {"mode", mode}});
    // The path, coloured by mode: a new segment at each change, starting where the last ended.
    if (k > 0 && s.mode != f.samples[k - 1].mode) {
      ++seg;
      const FlightSample& p = f.samples[k - 1];
      path.push_back({{"seg", seg}, {"t", p.t_s}, {"mode", mode}, {"x", Short(p.x_m)}, {"y", Short(p.y_m)}});
    }
    path.push_back({{"seg", seg}, {"t", s.t_s}, {"mode", mode}, {"x", Short(s.x_m)}, {"y", Short(s.y_m)}});
    for (std::size_t i = 0; i < n; ++i) {
      const ObjectSample& o = s.objects[i];
      objects.push_back({{"object", ObjectName(f, i)}, {"t", s.t_s}, {"x", Short(o.x_m)}, {"y", Short(o.y_m)},
                         {"rd", o.rd_m}, {"ttc", o.tracked ? NumberOrNull(o.ttc_s) : json(nullptr)},
                         {"threat", o.threat ? 1 : 0},
                         {"track_x", o.has_track ? json(Short(o.track_x_m)) : json(nullptr)},
                         {"track_y", o.has_track ? json(Short(o.track_y_m)) : json(nullptr)}});
    }
  }
  // Mode bands and threat windows, from the event log.
  const double end = f.metrics.end_time_s;
  json modes = json::array(), threats = json::array();
  double t0 = 0.0;
  std::string mode(engine::ToString(f.samples.empty() ? engine::Mode::kPilot : f.samples.front().mode));
  std::vector<double> open(n, -1.0);
  for (const engine::Event& e : f.metrics.events) {
    if (e.type == EventType::kMode) {
      if (e.t_s > t0 || !modes.empty()) modes.push_back({{"mode", mode}, {"t0", t0}, {"t1", e.t_s}});
      t0 = e.t_s;
      mode = engine::ToString(e.mode);
    } else if (e.type == EventType::kThreatOn && e.object >= 1 && static_cast<std::size_t>(e.object) <= n) {
      open[static_cast<std::size_t>(e.object - 1)] = e.t_s;
    } else if (e.type == EventType::kThreatOff && e.object >= 1 && static_cast<std::size_t>(e.object) <= n) {
      double& on = open[static_cast<std::size_t>(e.object - 1)];
      if (on >= 0.0) threats.push_back({{"object", ObjectName(f, static_cast<std::size_t>(e.object - 1))}, {"t0", on}, {"t1", e.t_s}});
      on = -1.0;
    }
  }
  modes.push_back({{"mode", mode}, {"t0", t0}, {"t1", end}});
  for (std::size_t i = 0; i < n; ++i) {
    if (open[i] >= 0.0) threats.push_back({{"object", ObjectName(f, i)}, {"t0", open[i]}, {"t1", end}});
  }
  // The zones, the LIDAR's field of view and blind sector, and the objects, at each instant.
  json instants = json::array(), circles = json::array(), sectors = json::array(), markers = json::array();
  const std::vector<Instant> at = FlightInstants(f);
  const engine::ZonesConfig& z = f.config.zones;
  const bool lidar = f.config.perception.mode == engine::PerceptionMode::kLidar;
  const double half_fov = f.config.perception.lidar.fov_deg / kDeg / 2.0;
  for (std::size_t k = 0; k < at.size(); ++k) {
    const int ik = static_cast<int>(k);
    const FlightSample& s = SampleAt(f, at[k].t_s);
    instants.push_back({{"instant", ik}, {"t", s.t_s}, {"label", at[k].label}});
    const std::pair<const char*, double> zones[] = {{"γ1 (D)", z.gamma1_m}, {"γ2 (C)", z.gamma2_m}, {"γ3 (A)", z.gamma3_m},
                                                    {"γ4 (Ω)", z.gamma4_m}};
    for (const auto& [name, r] : zones) AddCircle(circles, ik, name, "zone", s.x_m, s.y_m, r);
    if (lidar) {
      const double r = f.config.perception.lidar.range_max_m;
      AddSector(sectors, ik, "LIDAR field of view", "fov", s.x_m, s.y_m, r, s.yaw_rad - half_fov, s.yaw_rad + half_fov);
      if (half_fov < std::numbers::pi) {
        AddSector(sectors, ik, "blind sector", "blind", s.x_m, s.y_m, 0.35 * r,
                  s.yaw_rad + half_fov, s.yaw_rad + 2.0 * std::numbers::pi - half_fov);
      }
    }
    markers.push_back({{"instant", ik}, {"what", "UAV"}, {"x", Short(s.x_m)}, {"y", Short(s.y_m)},
                       {"label", "UAV, t = " + Num(s.t_s, 5) + " s"}});
    for (std::size_t i = 0; i < n; ++i) {
      const ObjectSample& o = s.objects[i];
      AddCircle(circles, ik, ObjectName(f, i), "object", o.x_m, o.y_m, f.config.scenario.objects[i].radius_m);
      markers.push_back({{"instant", ik}, {"what", ObjectName(f, i)}, {"x", Short(o.x_m)}, {"y", Short(o.y_m)},
                         {"label", std::to_string(i + 1)}});
    }
  }
  return {{id + "_uav", uav},         {id + "_path", path},
          {id + "_objects", objects}, {id + "_modes", modes},
          {id + "_threats", threats}, {id + "_instants", instants},
          {id + "_circles", circles}, {id + "_sectors", sectors},
          {id + "_markers", markers}, {id + "_milestones", FlightMilestones(f)}};
}

json FlightMilestones(const Flight& f) {
  // What the stack knew of the critical object and when (docs/failures.md): the run's record.
  const runner::EncounterRecord r = reports::ReplayRecord(f.config, f.metrics);
  json rows = json::array();
  if (r.object == 0) return rows;
  const std::string object = "object " + std::to_string(r.object);
  const double contact = r.collision ? r.first_collision_s : r.object_closest_s;
  for (const auto& [t, what] :
       {std::pair{r.first_in_range_s, "in LIDAR range"}, std::pair{r.first_in_view_s, "in view"},
        std::pair{r.first_return_s, "first return"}, std::pair{r.first_confirmed_s, "confirmed track"},
        std::pair{r.first_threat_s, "alert (first threat)"}, std::pair{r.last_confirmed_s, "last confirmed before the contact"},
        std::pair{contact, r.collision ? "collision" : "closest approach"}}) {
    if (std::isfinite(t)) rows.push_back({{"t", t}, {"label", object + ": " + what + " at " + Num(t, 5) + " s"}});
  }
  std::stable_sort(rows.begin(), rows.end(),
                   [](const json& a, const json& b) { return a["t"].get<double>() < b["t"].get<double>(); });
  return rows;
}

std::vector<Figure> FlightFigures(const Flight& f, const std::string& id) {
  const std::size_t n = f.config.scenario.objects.size();
  const engine::ZonesConfig& z = f.config.zones;
  const double end = f.metrics.end_time_s;

  // Fig. 6: north up, east right, one metre the same length on both axes.
  double x_lo = std::numeric_limits<double>::infinity(), x_hi = -x_lo, y_lo = x_lo, y_hi = -x_lo;
  const auto extend = [&](double x, double y, double r) {
    x_lo = std::min(x_lo, x - r), x_hi = std::max(x_hi, x + r), y_lo = std::min(y_lo, y - r), y_hi = std::max(y_hi, y + r);
  };
  for (const FlightSample& s : f.samples) {
    extend(s.x_m, s.y_m, z.gamma4_m);
    for (std::size_t i = 0; i < n; ++i) extend(s.objects[i].x_m, s.objects[i].y_m, f.config.scenario.objects[i].radius_m);
  }
  if (f.samples.empty()) extend(0.0, 0.0, 10.0);
  double east = y_hi - y_lo + 4.0, north = x_hi - x_lo + 4.0;
  east = std::max(east, north / 1.3);
  north = std::max(north, east * 0.55);
  const double width = 620.0, height = std::round(width * north / east);
  const double yc = 0.5 * (y_lo + y_hi), xc = 0.5 * (x_lo + x_hi);
  const json east_scale = {{"domain", {yc - east / 2, yc + east / 2}}, {"nice", false}, {"zero", false}};
  const json north_scale = {{"domain", {xc - north / 2, xc + north / 2}}, {"nice", false}, {"zero", false}};
  const auto map_xy = [&](const std::string& xf, const std::string& yf) {
    json ex = Field(yf, "quantitative", "y, east (m)");
    ex["scale"] = east_scale;
    json ny = Field(xf, "quantitative", "x, north (m)");
    ny["scale"] = north_scale;
    return json{{"x", ex}, {"y", ny}};
  };
  const std::vector<Instant> at = FlightInstants(f);
  json options = json::array(), labels = json::array();
  for (std::size_t k = 0; k < at.size(); ++k) {
    options.push_back(static_cast<int>(k));
    labels.push_back(Num(at[k].t_s, 5) + " s: " + at[k].label);
  }
  const json at_instant = {{"filter", "datum.instant == " + id + "_at"}};
  json layers = json::array();
  {  // object paths, truth
    json enc = map_xy("x", "y");
    enc["detail"] = {{"field", "object"}};
    enc["order"] = {{"field", "t"}};
    enc["color"] = {{"field", "object"}, {"type", "nominal"}, {"scale", ObjectScale(f)}, {"title", "object"}};
    layers.push_back({{"data", Data(id + "_objects")},
                      {"mark", {{"type", "line"}, {"name", "object_paths"}, {"clip", true}, {"strokeWidth", 1.5}}},
                      {"encoding", enc}});
  }
  {  // tracks: what perception saw
    json enc = map_xy("track_x", "track_y");
    enc["color"] = {{"field", "object"}, {"type", "nominal"}, {"scale", ObjectScale(f)}, {"legend", nullptr}};
    enc["tooltip"] = json::array({Field("object", "nominal", "track of"), Field("t", "quantitative", "t (s)"),
                                  Field("track_x", "quantitative", "x (m)"), Field("track_y", "quantitative", "y (m)")});
    layers.push_back({{"data", Data(id + "_objects")},
                      {"transform", {{{"filter", "isValid(datum.track_x)"}}}},
                      {"mark", {{"type", "point"}, {"name", "tracks"}, {"clip", true}, {"shape", "cross"}, {"size", 6},
                                {"strokeWidth", 0.5}, {"opacity", 0.5}}},
                      {"encoding", enc}});
  }
  {  // the zones and the objects' footprints at the chosen instant: circles of r metres, as
     // symbols whose bounding box is 2 r at the map's fixed scale
    json enc = map_xy("x", "y");
    enc["size"] = {{"field", "size"}, {"type", "quantitative"}, {"scale", nullptr}, {"legend", nullptr}};
    enc["strokeDash"] = {{"field", "kind"}, {"type", "nominal"}, {"title", "at the instant"},
                         {"scale", KindDashes()}};
    enc["tooltip"] = json::array({Field("ring", "nominal", "")});
    const double px_per_m = width / east;
    layers.push_back({{"data", Data(id + "_circles")},
                      {"transform", {at_instant, {{"calculate", "pow(2 * datum.r * " + Num(px_per_m, 12) + ", 2)"}, {"as", "size"}}}},
                      {"mark", {{"type", "point"}, {"name", "zones"}, {"shape", "circle"}, {"filled", false}, {"clip", true},
                                {"color", "#555"}, {"strokeWidth", 1}, {"opacity", 1}}},
                      {"encoding", enc}});
  }
  {  // the LIDAR's field of view and blind sector at the chosen instant
    json enc = map_xy("x", "y");
    enc["detail"] = {{"field", "ring"}};
    enc["order"] = {{"field", "k"}};
    enc["strokeDash"] = {{"field", "kind"}, {"type", "nominal"}, {"legend", nullptr},
                         {"scale", KindDashes()}};
    enc["tooltip"] = json::array({Field("ring", "nominal", "")});
    layers.push_back({{"data", Data(id + "_sectors")},
                      {"transform", {at_instant}},
                      {"mark", {{"type", "line"}, {"name", "sectors"}, {"clip", true}, {"color", "#555"}, {"strokeWidth", 1}}},
                      {"encoding", enc}});
  }
  {  // the UAV's path, coloured by mode
    json enc = map_xy("x", "y");
    enc["detail"] = {{"field", "seg"}};
    enc["order"] = {{"field", "t"}};
    enc["color"] = {{"field", "mode"}, {"type", "nominal"}, {"scale", ModeScale()}, {"title", "UAV mode"}};
    layers.push_back({{"data", Data(id + "_path")},
                      {"mark", {{"type", "line"}, {"name", "uav_path"}, {"clip", true}, {"strokeWidth", 2.5}}},
                      {"encoding", enc}});
  }
  {  // hover read-out along the path
    json enc = map_xy("x", "y");
    enc["tooltip"] = json::array({Field("t", "quantitative", "t (s)"), Field("mode", "nominal", "mode"),
                                  Field("speed", "quantitative", "speed (m/s)"), Field("x", "quantitative", "x (m)"),
                                  Field("y", "quantitative", "y (m)")});
    layers.push_back({{kInteractiveOnly, true},
                      {"data", Data(id + "_uav")},
                      {"mark", {{"type", "point"}, {"name", "uav_hover"}, {"opacity", 0}, {"size", 30}}},
                      {"encoding", enc}});
  }
  {  // the UAV and the objects at the instant
    json enc = map_xy("x", "y");
    enc["tooltip"] = json::array({Field("label", "nominal", "")});
    layers.push_back({{"data", Data(id + "_markers")},
                      {"transform", {at_instant}},
                      {"mark", {{"type", "point"}, {"name", "markers"}, {"filled", true}, {"color", "black"}, {"size", 30}}},
                      {"encoding", enc}});
    json tenc = map_xy("x", "y");
    tenc["text"] = {{"field", "label"}};
    layers.push_back({{"data", Data(id + "_markers")},
                      {"transform", {at_instant}},
                      {"mark", {{"type", "text"}, {"name", "marker_labels"}, {"dx", 8}, {"dy", -8}, {"align", "left"},
                                {"fontSize", 11}}},
                      {"encoding", tenc}});
  }
  const json flight_spec = {
      {"$schema", "https://vega.github.io/schema/vega-lite/v5.json"},
      {"width", width},
      {"height", height},
      {"params", {{{"name", id + "_at"}, {"value", 0},
                   {"bind", {{"input", "select"}, {"options", options}, {"labels", labels}, {"name", "zones and objects at "}}}}}},
      {"layer", layers},
      {"resolve", {{"scale", {{"color", "independent"}}}}},
  };

  // Fig. 7: panels on one time axis.
  const double rd_top = z.gamma1_m - z.gamma4_m + 4.0;
  double rd_lo = -1.0;
  for (const engine::ObjectMetrics& o : f.metrics.objects) {
    if (std::isfinite(o.min_rd_m)) rd_lo = std::min(rd_lo, o.min_rd_m - 0.5);
  }
  const json object_color = {{"field", "object"}, {"type", "nominal"}, {"scale", ObjectScale(f)}, {"title", "object"}};
  const auto panel = [&](const std::string& title, json layer, double h) {
    return json{{"height", h}, {"width", 640}, {"title", {{"text", title}, {"anchor", "start"}, {"fontSize", 12}}},
                {"layer", std::move(layer)},
                {"resolve", {{"scale", {{"color", "independent"}, {"strokeDash", "independent"}}}}}};
  };
  const auto rules = [](const json& values, const std::string& name) {
    return json{{"data", {{"values", values}}},
                {"mark", {{"type", "rule"}, {"name", name}, {"strokeDash", {4, 3}}, {"color", "#777"}}},
                {"encoding", {{"y", {{"field", "y"}, {"type", "quantitative"}}},
                              {"tooltip", json::array({Field("label", "nominal", "")})}}}};
  };
  json panels = json::array();
  {  // R_d per object, with 0 and the zones' thresholds
    json rd_y = Field("rd", "quantitative", "R_d (m)");
    rd_y["scale"] = {{"domain", {rd_lo, rd_top}}, {"nice", false}};
    json layer = json::array({ModeBands(id, end),
                              rules(json::array({{{"y", 0.0}, {"label", "collision: R_d = 0"}},
                                                 {{"y", z.gamma3_m - z.gamma4_m}, {"label", "zone A from here down"}},
                                                 {{"y", z.gamma2_m - z.gamma4_m}, {"label", "zone C from here down"}},
                                                 {{"y", z.gamma1_m - z.gamma4_m}, {"label", "zone D from here down"}}}),
                                    "rd_thresholds"),
                              {{"data", Data(id + "_objects")},
                               {"mark", {{"type", "line"}, {"name", "rd_lines"}, {"clip", true}}},
                               {"encoding", {{"x", TimeAxis(end, false)}, {"y", rd_y}, {"color", object_color}}}}});
    for (json& l : HoverLayers(id + "_objects", id + "_hover_rd",
                               json::array({Field("t", "quantitative", "t (s)"), Field("object", "nominal", "object"),
                                            Field("rd", "quantitative", "R_d (m)")}))) {
      l["encoding"]["x"] = TimeAxis(end, false);
      layer.push_back(l);
    }
    panels.push_back(panel("R_d per object: the separation beyond the anti-object zone (Eq. 17)", layer, 150));
  }
  {  // TTC, where a track holds the object, with its threshold
    json ttc_y = Field("ttc", "quantitative", "TTC (s)");
    ttc_y["scale"] = {{"domain", {0.0, 3.0 * z.ttc_threshold_s}}, {"nice", false}};
    json layer = json::array({ModeBands(id, end),
                              rules(json::array({{{"y", z.ttc_threshold_s}, {"label", "τ: threat in C below this"}}}),
                                    "ttc_threshold"),
                              {{"data", Data(id + "_objects")},
                               {"transform", {{{"filter", "isValid(datum.ttc)"}}}},
                               {"mark", {{"type", "point"}, {"name", "ttc_points"}, {"clip", true}, {"size", 6}, {"filled", true}}},
                               {"encoding", {{"x", TimeAxis(end, false)}, {"y", ttc_y}, {"color", object_color},
                                             {"tooltip", json::array({Field("t", "quantitative", "t (s)"),
                                                                      Field("object", "nominal", "object"),
                                                                      Field("ttc", "quantitative", "TTC (s)")})}}}}});
    panels.push_back(panel("Time to contact, as perception evaluates it", layer, 110));
  }
  const auto folded = [&](const std::string& title, const std::string& name, const std::vector<std::pair<std::string, std::string>>& series,
                          const std::string& y_title, const json& extra_rules, double h) {
    json fields = json::array(), names = json::array(), dashes = json::array(),
         tooltip = json::array({Field("t", "quantitative", "t (s)")});
    for (const auto& [field, label] : series) {
      fields.push_back(field);
      names.push_back(label);
      // What the vehicle did, solid; what it was told, dashed.
      dashes.push_back(label.rfind("commanded", 0) == 0 ? json::array({5, 3}) : json::array({1, 0}));
      tooltip.push_back(Field(field, "quantitative", label));
    }
    std::string expr;
    for (const auto& [field, label] : series) expr += "datum.key == '" + field + "' ? '" + label + "' : ";
    expr += "datum.key";
    json layer = json::array({ModeBands(id, end)});
    if (!extra_rules.is_null()) layer.push_back(extra_rules);
    layer.push_back({{"data", Data(id + "_uav")},
                     {"transform", {{{"fold", fields}}, {{"calculate", expr}, {"as", "series"}}}},
                     {"mark", {{"type", "line"}, {"name", name}, {"clip", true}}},
                     {"encoding", {{"x", TimeAxis(end, false)}, {"y", Field("value", "quantitative", y_title)},
                                   {"color", {{"field", "series"}, {"type", "nominal"}, {"title", nullptr},
                                              {"scale", {{"domain", names}, {"scheme", "tableau10"}}}}},
                                   {"strokeDash", {{"field", "series"}, {"type", "nominal"}, {"legend", nullptr},
                                                   {"scale", {{"domain", names}, {"range", dashes}}}}}}}});
    for (json& l : HoverLayers(id + "_uav", id + "_hover_" + name, tooltip)) {
      l["encoding"]["x"] = TimeAxis(end, false);
      layer.push_back(l);
    }
    return panel(title, layer, h);
  };
  panels.push_back(folded("Horizontal speed and the commanded speed, against r_max", "speed_lines",
                          {{"speed", "speed"}, {"cmd_speed", "commanded"}}, "m/s",
                          rules(json::array({{{"y", f.config.avoider.r_max_mps}, {"label", "r_max"}}}), "r_max"), 110));
  panels.push_back(folded("Heading: yaw and the commanded velocity's direction", "heading_lines",
                          {{"yaw_deg", "yaw"}, {"cmd_heading_deg", "commanded direction"}}, "deg", nullptr, 110));
  panels.push_back(folded("Velocity, commanded and actual", "velocity_lines",
                          {{"vx", "v_x"}, {"cmd_vx", "commanded v_x"}, {"vy", "v_y"}, {"cmd_vy", "commanded v_y"}}, "m/s",
                          nullptr, 120));
  {  // the supervisor's mode and each object's threat windows
    json layer = json::array();
    json x = Field("t0", "quantitative", "t (s)");
    x["scale"] = {{"domain", {0.0, end}}, {"nice", false}};
    layer.push_back({{"data", Data(id + "_modes")},
                     {"mark", {{"type", "rect"}, {"name", "mode_bands"}}},
                     {"encoding", {{"x", x}, {"x2", {{"field", "t1"}}}, {"y", {{"datum", "mode"}, {"type", "nominal"}, {"title", nullptr}}},
                                   {"color", {{"field", "mode"}, {"type", "nominal"}, {"scale", ModeScale()}, {"title", "mode"}}},
                                   {"tooltip", json::array({Field("mode", "nominal", "mode"), Field("t0", "quantitative", "from (s)"),
                                                            Field("t1", "quantitative", "to (s)")})}}}});
    layer.push_back({{"data", Data(id + "_threats")},
                     {"mark", {{"type", "rect"}, {"name", "threat_windows"}, {"color", "#b279a2"}}},
                     {"encoding", {{"x", x}, {"x2", {{"field", "t1"}}},
                                   {"y", {{"field", "object"}, {"type", "nominal"}, {"title", nullptr},
                                          {"scale", {{"domain", [&] {
                                                        json d = json::array({"mode"});
                                                        for (std::size_t i = 0; i < n; ++i) d.push_back(ObjectName(f, i));
                                                        return d;
                                                      }()}}}}},
                                   {"tooltip", json::array({Field("object", "nominal", "threat"), Field("t0", "quantitative", "on (s)"),
                                                            Field("t1", "quantitative", "off (s)")})}}}});
    // The critical object's milestones across the strip, each with its label on hover.
    layer.push_back({{"data", Data(id + "_milestones")},
                     {"mark", {{"type", "rule"}, {"name", "milestones"}, {"color", "#000"}, {"strokeDash", {2, 2}}}},
                     {"encoding",
                      {{"x", {{"field", "t"}, {"type", "quantitative"}}},
                       {"tooltip", json::array({Field("label", "nominal", "milestone")})}}}});
    json p = panel("Supervisor mode, when each object is a threat, and the critical object's milestones (dotted)", layer,
                   22.0 * static_cast<double>(n + 1));
    p["layer"][0]["encoding"]["y"]["scale"] = p["layer"][1]["encoding"]["y"]["scale"];
    p["layer"][0]["encoding"]["x"]["title"] = "t (s)";
    panels.push_back(p);
  }
  const json series_spec = {
      {"$schema", "https://vega.github.io/schema/vega-lite/v5.json"},
      {"vconcat", panels},
      {"spacing", 8},
      {"resolve", {{"scale", {{"x", "shared"}, {"color", "independent"}, {"strokeDash", "independent"}}}}},
  };
  return {{id + "_flight", "The flight from above (Fig. 6)", flight_spec},
          {id + "_timeseries", "Over time (Fig. 7)", series_spec}};
}

std::string FlightTablesHtml(const Flight& f) {
  const engine::RunMetrics& m = f.metrics;
  std::string h = "<table class=\"events\"><caption>Events</caption><tr><th>t (s)</th><th>event</th><th>object</th>"
                  "<th>zone</th><th>mode</th></tr>\n";
  for (const engine::Event& e : m.events) {
    h += "<tr><td>" + Num(e.t_s, 6) + "</td><td>" + std::string(engine::ToString(e.type)) + "</td><td>" +
         (e.type == EventType::kMode ? std::string() : std::to_string(e.object)) + "</td><td>" +
         (e.type == EventType::kZone || e.type == EventType::kThreatOn || e.type == EventType::kThreatOff
              ? Escape(std::string(engine::ToString(e.zone)))
              : std::string()) +
         "</td><td>" + std::string(engine::ToString(e.mode)) + "</td></tr>\n";
  }
  if (m.avoidance.events_dropped > 0) {
    h += "<tr><td colspan=\"5\">" + std::to_string(m.avoidance.events_dropped) + " later events not logged</td></tr>\n";
  }
  h += "</table>\n<table class=\"objects\"><caption>Objects</caption><tr><th>object</th><th>radius (m)</th>"
       "<th>min R_d (m)</th><th>at t (s)</th><th>first threat (s)</th><th>collision from (s)</th></tr>\n";
  for (std::size_t i = 0; i < m.objects.size(); ++i) {
    const engine::ObjectMetrics& o = m.objects[i];
    h += "<tr><td>" + Escape(ObjectName(f, i)) + "</td><td>" + Num(f.config.scenario.objects[i].radius_m) + "</td><td>" +
         Num(o.min_rd_m, 6) + "</td><td>" + Num(o.t_min_rd_s, 6) + "</td><td>" + Num(o.first_threat_s, 6) + "</td><td>" +
         (o.collided() ? Num(o.first_collision_s, 6) : std::string("no collision")) + "</td></tr>\n";
  }
  h += "</table>\n";
  return h;
}

Section FlightSection(const Flight& f, const std::string& id, const std::string& title, const std::string& caption_html) {
  const engine::RunMetrics& m = f.metrics;
  std::string html = caption_html;
  html += "<p class=\"verdict " + std::string(m.collision() ? "bad" : "good") + "\">" +
          (m.collision() ? "Collision from t = " + Num(m.first_collision_s(), 6) + " s"
                         : std::string("No collision")) +
          "; min R_d " + Num(m.min_rd_m, 6) + " m; max speed " + Num(m.max_speed_mps) + " m/s (r_max " +
          Num(f.config.avoider.r_max_mps) + "); " + Num(m.avoidance.time_in_avoid_s) + " s in AVOID";
  if (m.divergence != engine::Divergence::kNone) {
    html += "; <b>diverged</b> at t = " + Num(m.end_time_s, 6) + " s (" + Escape(std::string(engine::ToString(m.divergence))) + ")";
  }
  html += ".</p>\n";
  const runner::EncounterRecord r = reports::ReplayRecord(f.config, f.metrics);
  if (!r.cause.empty()) {
    html += "<p>Why (docs/failures.md): <b>" + Escape(r.cause) +
            (r.cause_detail.empty() ? "" : " (" + Escape(r.cause_detail) + ")") + "</b>, object " + std::to_string(r.object) +
            (r.object_class.empty() ? "" : " (" + Escape(r.object_class) + ")") +
            "; its milestones are the dotted rules of the mode strip.</p>\n";
  }
  return {title, html, FlightFigures(f, id), FlightTablesHtml(f)};
}

}  // namespace saa::pages
