#include "avoiders/conformance_cases.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numbers>

#include "engine/evaluation.h"
#include "engine/json_input.h"
#include "engine/lidar.h"
#include "engine/vehicle.h"

namespace saa::avoiders::conformance {
namespace {

using Eigen::Vector2d;
constexpr double kPi = std::numbers::pi;

const engine::Lidar& TheLidar() {
  static const engine::Lidar lidar{engine::LidarConfig{}};
  return lidar;
}

engine::ZonesConfig ZonesFor(double uav_radius_m) {
  engine::ZonesConfig z;
  z.gamma4_m = uav_radius_m;
  return z;
}

engine::Engagement EngagementOf(const CaseInput& c, const CaseObject& o) {
  return engine::Engage(c.uav_position_m, c.uav_velocity_mps, o.position_m, o.velocity_mps, o.radius_m, ZonesFor(c.uav_radius_m),
                        engine::TtcModel::kPaper);
}

double Heading(const Vector2d& v, double otherwise) { return v.norm() > 1e-9 ? std::atan2(v.y(), v.x()) : otherwise; }

double Mirror(double angle) { return -angle; }
Vector2d Mirror(const Vector2d& v) { return {v.x(), -v.y()}; }

// The number of significant decimal digits `x` needs to print back exactly: 0 for 0. From the
// shortest form that reads back (std::to_chars): its mantissa's digits, less leading and
// trailing zeros.
std::size_t Digits(double x) {
  if (x == 0) return 0;
  char buf[40];
  const auto end = std::to_chars(buf, buf + sizeof buf, x).ptr;
  std::string digits;
  for (const char* c = buf; c != end && *c != 'e'; ++c) {
    if (*c >= '0' && *c <= '9') digits += *c;
  }
  const std::size_t first = digits.find_first_not_of('0'), last = digits.find_last_not_of('0');
  return first == std::string::npos ? 0 : last - first + 1;
}

double RoundTo(double x, int significant) {
  char buf[64];
  const auto end = std::to_chars(buf, buf + sizeof buf, x, std::chars_format::scientific, significant - 1).ptr;
  double y = x;
  std::from_chars(buf, end, y);
  return y;
}

// The real numbers of a case a shrink may simplify, each with its domain.
struct Real {
  double* value;
  double lo;     // the value must be ≥ lo …
  bool lo_open;  // … or > lo
};

std::vector<Real> RealsOf(CaseInput& c) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<Real> r = {{&c.t_s, 0, false},
                         {&c.uav_position_m.x(), -inf, false},
                         {&c.uav_position_m.y(), -inf, false},
                         {&c.uav_velocity_mps.x(), -inf, false},
                         {&c.uav_velocity_mps.y(), -inf, false},
                         {&c.uav_yaw_rad, -inf, false},
                         {&c.yaw_at_onset_rad, -inf, false},
                         {&c.altitude_m, 0, true},
                         {&c.pilot_velocity_mps.x(), -inf, false},
                         {&c.pilot_velocity_mps.y(), -inf, false},
                         {&c.r_max_mps, 0, true},
                         {&c.uav_radius_m, 0, true}};
  for (CaseObject& o : c.objects) {
    r.push_back({&o.position_m.x(), -inf, false});
    r.push_back({&o.position_m.y(), -inf, false});
    r.push_back({&o.velocity_mps.x(), -inf, false});
    r.push_back({&o.velocity_mps.y(), -inf, false});
    r.push_back({&o.radius_m, 0, false});
  }
  return r;
}

std::string Hex(double x) {
  std::uint64_t bits;
  std::memcpy(&bits, &x, sizeof bits);
  char buf[24];
  std::snprintf(buf, sizeof buf, "0x%016llx", static_cast<unsigned long long>(bits));
  return buf;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// JSON reading with errors that name the case and the key.
struct Reader {
  const nlohmann::json& j;
  std::string where;
  const nlohmann::json& At(const char* key) const {
    if (!j.is_object()) throw engine::InputError(where + ": must be an object");
    const auto it = j.find(key);
    if (it == j.end()) throw engine::InputError(where + "/" + key + ": missing");
    return *it;
  }
  double Number(const char* key) const {
    const nlohmann::json& v = At(key);
    if (!v.is_number()) throw engine::InputError(where + "/" + key + ": must be a number");
    return v.get<double>();
  }
  Vector2d Vector(const char* key) const {
    const nlohmann::json& v = At(key);
    if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
      throw engine::InputError(where + "/" + key + ": must be [x, y], two numbers");
    }
    return {v[0].get<double>(), v[1].get<double>()};
  }
  bool Bool(const char* key) const {
    const nlohmann::json& v = At(key);
    if (!v.is_boolean()) throw engine::InputError(where + "/" + key + ": must be true or false");
    return v.get<bool>();
  }
  void Only(std::initializer_list<const char*> keys) const {
    for (const auto& item : j.items()) {
      const std::string k = item.key();
      if (std::none_of(keys.begin(), keys.end(), [&k](const char* known) { return k == known; })) {
        throw engine::InputError(where + "/" + k + ": unknown key");
      }
    }
  }
};

}  // namespace

bool CaseInput::operator==(const CaseInput& o) const {
  return t_s == o.t_s && uav_position_m == o.uav_position_m && uav_velocity_mps == o.uav_velocity_mps &&
         uav_yaw_rad == o.uav_yaw_rad && yaw_at_onset_rad == o.yaw_at_onset_rad && altitude_m == o.altitude_m &&
         pilot_velocity_mps == o.pilot_velocity_mps && r_max_mps == o.r_max_mps && uav_radius_m == o.uav_radius_m &&
         objects == o.objects && scan == o.scan;
}

int CaseInput::threats() const {
  return static_cast<int>(std::count_if(objects.begin(), objects.end(), [](const CaseObject& o) { return o.threat; }));
}

Materialized::Materialized(const CaseInput& c, int padding) {
  threats_.resize(static_cast<std::size_t>(padding));
  tracks_.resize(static_cast<std::size_t>(padding));
  std::vector<engine::ObjectState> seen;
  for (const CaseObject& o : c.objects) {
    if (o.threat) {
      engine::Threat t;
      t.position_m = o.position_m;
      t.velocity_mps = o.velocity_mps;
      t.radius_m = o.radius_m;
      t.track_id = o.track_id;
      t.engagement = EngagementOf(c, o);
      threats_.push_back(t);
    }
    if (o.tracked) {
      engine::Track tr;
      tr.id = o.track_id;
      tr.position_m = o.position_m;
      tr.velocity_mps = o.velocity_mps;
      tr.radius_m = o.radius_m;
      tr.confirmed = true;
      tr.radius_fitted = true;
      tr.time_s = c.t_s;
      tr.last_update_s = c.t_s;
      tr.history = 0x1f;
      tr.scans = 5;
      tracks_.push_back(tr);
    }
    seen.push_back({o.position_m, o.velocity_mps, o.radius_m});
  }
  if (c.scan) {
    const engine::Lidar& lidar = TheLidar();
    scan_ = lidar.MakeScan();
    engine::StateVector x = engine::StateVector::Zero();
    x[engine::state::kX] = c.uav_position_m.x();
    x[engine::state::kY] = c.uav_position_m.y();
    x[engine::state::kZ] = -c.altitude_m;
    x[engine::state::kVx] = c.uav_velocity_mps.x();
    x[engine::state::kVy] = c.uav_velocity_mps.y();
    x[engine::state::kYaw] = c.uav_yaw_rad;
    lidar.Scan(x, seen, 0, nullptr, scan_);
    scan_.time_s = c.t_s;
  }
  input_.t_s = c.t_s;
  input_.uav_position_m = c.uav_position_m;
  input_.uav_velocity_mps = c.uav_velocity_mps;
  input_.uav_yaw_rad = c.uav_yaw_rad;
  input_.yaw_at_onset_rad = c.yaw_at_onset_rad;
  input_.altitude_m = c.altitude_m;
  input_.pilot_velocity_mps = c.pilot_velocity_mps;
  input_.r_max_mps = c.r_max_mps;
  input_.uav_radius_m = c.uav_radius_m;
  input_.threats = std::span<const engine::Threat>(threats_).subspan(static_cast<std::size_t>(padding));
  input_.tracks = std::span<const engine::Track>(tracks_).subspan(static_cast<std::size_t>(padding));
  input_.scan = c.scan ? &scan_ : nullptr;
}

CaseInput RandomCase(engine::UniformSequence& seq) {
  Draw d{seq};
  CaseInput c;
  c.label = "a random input";
  c.t_s = d(0, 600);
  const double where = d(0, 1);
  const double span = where < 0.7 ? 50 : where < 0.9 ? 1e4 : 1e5;
  c.uav_position_m = {d(-span, span), d(-span, span)};
  const double heading = d.Angle();
  c.uav_velocity_mps = d.Chance(0.15) ? Vector2d::Zero() : d.Polar(d(0, 4), heading);
  c.uav_yaw_rad = d.Chance(0.7) ? heading + d(-0.3, 0.3) : d.Angle();
  c.yaw_at_onset_rad = c.uav_yaw_rad + d(-kPi / 2, kPi / 2);
  c.altitude_m = d(0.5, 30);
  const double r = d(0, 1);
  c.r_max_mps = r < 0.1 ? d(0.005, 0.1) : r < 0.9 ? d(0.3, 4) : d(4, 20);
  const double p = d(0, 1);
  const double pilot_speed = p < 0.1 ? 0 : p < 0.65 ? d(0, c.r_max_mps) : p < 0.95 ? d(c.r_max_mps, 3 * c.r_max_mps) : d(5, 15);
  c.pilot_velocity_mps = d.Polar(pilot_speed, d.Chance(0.6) ? heading + d(-0.5, 0.5) : d.Angle());
  c.uav_radius_m = d.Chance(0.8) ? 1.5 : d(0.2, 3);
  const double n = d(0, 1);
  const int objects = n < 0.1 ? 0 : n < 0.65 ? d.Int(1, 4) : n < 0.9 ? d.Int(5, 16) : d.Int(17, 64);
  const int first_id = d.Chance(0.7) ? 1 : d.Int(1, 100000);
  const engine::ZonesConfig zones = ZonesFor(c.uav_radius_m);
  for (int k = 0; k < objects; ++k) {
    CaseObject o;
    if (k > 0 && d.Chance(0.08)) {
      o = c.objects[static_cast<std::size_t>(d.Int(0, k - 1))];  // on top of another object
    } else {
      o.radius_m = d.Chance(0.05) ? 0 : d.Chance(0.95) ? d(0.05, 3) : d(3, 10);
      const double kind = d(0, 1);
      const double range = kind < 0.05   ? (d.Chance(0.5) ? 0 : d(1e-9, 1e-3))
                           : kind < 0.15 ? d(0, c.uav_radius_m + o.radius_m)
                           : kind < 0.75 ? d(c.uav_radius_m, 30)
                           : kind < 0.92 ? d(30, 200)
                                         : d(1e3, 1e4);
      const double bearing = d.Angle();
      o.position_m = c.uav_position_m + d.Polar(range, bearing);
      const double motion = d(0, 1);
      o.velocity_mps = motion < 0.15   ? Vector2d::Zero()
                       : motion < 0.25 ? c.uav_velocity_mps
                       : motion < 0.6  ? d.Polar(d(0, 6), bearing + kPi + d(-0.3, 0.3))  // towards the UAV
                       : motion < 0.95 ? d.Polar(d(0, 6), d.Angle())
                                       : d.Polar(d(20, 60), d.Angle());
    }
    o.track_id = first_id + k;
    o.threat = engine::IsThreat(EngagementOf(c, o), zones) ? d.Chance(0.9) : d.Chance(0.4);
    o.tracked = d.Chance(0.85);
    c.objects.push_back(o);
  }
  c.scan = d.Chance(0.7);
  return c;
}

std::vector<CaseInput> RandomSequence(engine::UniformSequence& seq, int length, int max_objects) {
  Draw d{seq};
  constexpr double kDt = 1.0 / 40.0;
  CaseInput c;
  c.t_s = d.Chance(0.5) ? 0 : d(0, 300);
  c.uav_position_m = d.Chance(0.7) ? Vector2d(d(-50, 50), d(-50, 50)) : Vector2d(d(-1e5, 1e5), d(-1e5, 1e5));
  c.r_max_mps = d.Chance(0.8) ? d(0.5, 3) : d(0.05, 8);
  c.uav_radius_m = d.Chance(0.8) ? 1.5 : d(0.3, 3);
  c.altitude_m = d(1, 20);
  c.scan = d.Chance(0.7);
  double pilot_heading = d.Angle();
  const double pilot_speed = d.Chance(0.1) ? 0 : d(0.2, 1.5 * c.r_max_mps);
  const double turn_rate = d.Chance(0.5) ? 0 : d(-0.6, 0.6);
  c.uav_velocity_mps = d.Polar(d(0, pilot_speed), pilot_heading + d(-0.5, 0.5));
  c.uav_yaw_rad = Heading(c.uav_velocity_mps, pilot_heading);
  const int objects = d.Int(1, std::max(1, max_objects));
  const int first_id = d.Chance(0.7) ? 1 : d.Int(1, 100000);
  for (int k = 0; k < objects; ++k) {
    CaseObject o;
    o.radius_m = d(0.1, 2.5);
    // On a course that passes near where the UAV will be in a few seconds, or anywhere.
    const double bearing = d.Angle(), range = d(c.uav_radius_m + o.radius_m + 0.5, 30);
    o.position_m = c.uav_position_m + d.Polar(range, bearing);
    const double speed = d.Chance(0.15) ? 0 : d(0.2, 6);
    if (d.Chance(0.7)) {
      const double ahead = d(1, 8);
      const Vector2d meet = c.uav_position_m + ahead * c.uav_velocity_mps + d.Polar(d(0, 3), d.Angle());
      const Vector2d to = meet - o.position_m;
      o.velocity_mps = to.norm() > 0 ? Vector2d(to * (std::min(speed, to.norm() / ahead) / to.norm())) : Vector2d::Zero();
    } else {
      o.velocity_mps = d.Polar(speed, d.Angle());
    }
    o.track_id = first_id + k;
    o.tracked = d.Chance(0.9);
    c.objects.push_back(o);
  }
  const engine::ZonesConfig zones = ZonesFor(c.uav_radius_m);
  std::vector<CaseInput> out;
  out.reserve(static_cast<std::size_t>(length));
  bool avoiding = false;
  for (int step = 0; step < length; ++step) {
    c.pilot_velocity_mps = d.Polar(pilot_speed, pilot_heading);
    bool any = false;
    for (CaseObject& o : c.objects) {
      o.threat = engine::IsThreat(EngagementOf(c, o), zones);
      any = any || o.threat;
    }
    if (any && !avoiding) c.yaw_at_onset_rad = c.uav_yaw_rad;
    if (!any) c.yaw_at_onset_rad = c.uav_yaw_rad;
    avoiding = any;
    c.label = "step " + std::to_string(step + 1) + " of an encounter";
    out.push_back(c);
    // 40 Hz later: the objects move on, the UAV follows the pilot with a 0.5 s lag.
    c.t_s += kDt;
    for (CaseObject& o : c.objects) o.position_m += kDt * o.velocity_mps;
    c.uav_velocity_mps += (kDt / 0.5) * (c.pilot_velocity_mps - c.uav_velocity_mps);
    c.uav_position_m += kDt * c.uav_velocity_mps;
    c.uav_yaw_rad = Heading(c.uav_velocity_mps, c.uav_yaw_rad);
    pilot_heading += kDt * turn_rate;
  }
  return out;
}

CaseInput Mirrored(const CaseInput& c) {
  CaseInput m = c;
  m.uav_position_m = Mirror(c.uav_position_m);
  m.uav_velocity_mps = Mirror(c.uav_velocity_mps);
  m.pilot_velocity_mps = Mirror(c.pilot_velocity_mps);
  m.uav_yaw_rad = Mirror(c.uav_yaw_rad);
  m.yaw_at_onset_rad = Mirror(c.yaw_at_onset_rad);
  for (CaseObject& o : m.objects) {
    o.position_m = Mirror(o.position_m);
    o.velocity_mps = Mirror(o.velocity_mps);
  }
  m.label = c.label + ", mirrored";
  return m;
}

namespace {

// The scripted scenes' UAV: at the origin, flying (1, 0.2) m/s, its pilot commanding (1.2, 0.3).
CaseInput ScriptedUav(std::string label) {
  CaseInput c;
  c.label = std::move(label);
  c.uav_velocity_mps = {1.0, 0.2};
  c.pilot_velocity_mps = {1.2, 0.3};
  c.uav_yaw_rad = std::atan2(0.2, 1.0);
  c.yaw_at_onset_rad = c.uav_yaw_rad - 0.1;
  c.altitude_m = 2.0;
  return c;
}

}  // namespace

std::vector<CaseInput> ScriptedScenes() {
  std::vector<CaseInput> out;
  for (int n = 1; n <= 10; ++n) {
    for (std::uint64_t k = 0; k < 20; ++k) {
      const engine::CounterRng rng(21, k, engine::Stream::kGeometry);
      std::uint64_t j = 0;
      auto u = [&](double lo, double hi) { return lo + (hi - lo) * engine::UniformOpen01(rng.Words(0, j++)[0]); };
      CaseInput c = ScriptedUav(std::to_string(n) + " threat(s), set " + std::to_string(k));
      for (int i = 0; i < n; ++i) {
        CaseObject o;
        const double bearing = u(-3.14, 3.14), range = u(2.5, 20);
        o.position_m = range * Vector2d(std::cos(bearing), std::sin(bearing));
        const double speed = u(0, 4), heading = u(-3.14, 3.14);
        o.velocity_mps = speed * Vector2d(std::cos(heading), std::sin(heading));
        o.radius_m = u(0.2, 2);
        o.track_id = i + 1;
        c.objects.push_back(o);
      }
      out.push_back(std::move(c));
    }
  }
  return out;
}

std::vector<CaseInput> DegenerateScenes() {
  std::vector<CaseInput> out;
  auto add = [&](std::string label, std::vector<std::pair<Vector2d, Vector2d>> objects, double radius, auto&& tweak) {
    CaseInput c = ScriptedUav(std::move(label));
    tweak(c);
    int id = 1;
    for (const auto& [p, v] : objects) {
      CaseObject o;
      o.position_m = c.uav_position_m + p;
      o.velocity_mps = v;
      o.radius_m = radius;
      o.track_id = id++;
      o.tracked = c.scan;
      c.objects.push_back(o);
    }
    out.push_back(std::move(c));
  };
  auto none = [](CaseInput&) {};
  const Vector2d zero(0.0, 0.0), ahead(4.0, 0.0), closing(-1.5, 0.0);
  add("an object at the UAV's centre, at rest", {{zero, zero}}, 0.5, none);
  add("an object at the UAV's centre, moving", {{zero, closing}}, 0.5, none);
  add("an object overlapping the UAV (R_d < 0)", {{{1.0, 0.0}, closing}}, 1.0, none);
  add("two objects on top of each other", {{ahead, closing}, {ahead, closing}}, 0.5, none);
  add("ten identical objects", std::vector<std::pair<Vector2d, Vector2d>>(10, {ahead, closing}), 0.5, none);
  add("an object of zero radius", {{ahead, closing}}, 0.0, none);
  add("an object moving with the UAV (no relative motion)", {{ahead, {1.0, 0.2}}}, 0.5, none);
  add("UAV and pilot at rest", {{ahead, closing}}, 0.5, [](CaseInput& c) {
    c.uav_velocity_mps = {0.0, 0.0};
    c.pilot_velocity_mps = {0.0, 0.0};
    c.uav_yaw_rad = 0.0;
  });
  add("an object 10 km away", {{{1e4, 0.0}, closing}}, 0.5, none);
  add("an object closing at 50 m/s", {{{30.0, 0.0}, {-50.0, 0.0}}}, 0.5, none);
  add("threats with no tracks and no scan", {{ahead, closing}}, 0.5, [](CaseInput& c) { c.scan = false; });
  add("r_max of 1 cm/s", {{ahead, closing}}, 0.5, [](CaseInput& c) { c.r_max_mps = 0.01; });
  add("a pilot commanding 10 m/s", {{ahead, closing}}, 0.5, [](CaseInput& c) { c.pilot_velocity_mps = {10.0, 0.0}; });
  add("the UAV 100 km from the origin", {{ahead, closing}}, 0.5, [](CaseInput& c) { c.uav_position_m = {1e5, -1e5}; });
  return out;
}

nlohmann::ordered_json ToJson(const CaseInput& c) {
  auto vec = [](const Vector2d& v) { return nlohmann::ordered_json::array({v.x(), v.y()}); };
  nlohmann::ordered_json objects = nlohmann::ordered_json::array();
  for (const CaseObject& o : c.objects) {
    objects.push_back({{"position_m", vec(o.position_m)},
                       {"velocity_mps", vec(o.velocity_mps)},
                       {"radius_m", o.radius_m},
                       {"track_id", o.track_id},
                       {"threat", o.threat},
                       {"tracked", o.tracked}});
  }
  return {{"t_s", c.t_s},
          {"uav_position_m", vec(c.uav_position_m)},
          {"uav_velocity_mps", vec(c.uav_velocity_mps)},
          {"uav_yaw_rad", c.uav_yaw_rad},
          {"yaw_at_onset_rad", c.yaw_at_onset_rad},
          {"altitude_m", c.altitude_m},
          {"pilot_velocity_mps", vec(c.pilot_velocity_mps)},
          {"r_max_mps", c.r_max_mps},
          {"uav_radius_m", c.uav_radius_m},
          {"scan", c.scan},
          {"objects", objects}};
}

CaseInput CaseFromJson(const nlohmann::json& j, const std::string& where) {
  const Reader r{j, where};
  r.Only({"t_s", "uav_position_m", "uav_velocity_mps", "uav_yaw_rad", "yaw_at_onset_rad", "altitude_m", "pilot_velocity_mps",
          "r_max_mps", "uav_radius_m", "scan", "objects"});
  CaseInput c;
  c.label = where;
  c.t_s = r.Number("t_s");
  c.uav_position_m = r.Vector("uav_position_m");
  c.uav_velocity_mps = r.Vector("uav_velocity_mps");
  c.uav_yaw_rad = r.Number("uav_yaw_rad");
  c.yaw_at_onset_rad = r.Number("yaw_at_onset_rad");
  c.altitude_m = r.Number("altitude_m");
  c.pilot_velocity_mps = r.Vector("pilot_velocity_mps");
  c.r_max_mps = r.Number("r_max_mps");
  c.uav_radius_m = r.Number("uav_radius_m");
  c.scan = r.Bool("scan");
  if (!(c.r_max_mps > 0)) throw engine::InputError(where + "/r_max_mps: must be > 0");
  if (!(c.uav_radius_m > 0)) throw engine::InputError(where + "/uav_radius_m: must be > 0");
  const nlohmann::json& objects = r.At("objects");
  if (!objects.is_array()) throw engine::InputError(where + "/objects: must be an array");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Reader o{objects[i], where + "/objects/" + std::to_string(i)};
    o.Only({"position_m", "velocity_mps", "radius_m", "track_id", "threat", "tracked"});
    CaseObject x;
    x.position_m = o.Vector("position_m");
    x.velocity_mps = o.Vector("velocity_mps");
    x.radius_m = o.Number("radius_m");
    if (!(x.radius_m >= 0)) throw engine::InputError(o.where + "/radius_m: must be >= 0");
    const nlohmann::json& id = o.At("track_id");
    if (!id.is_number_integer()) throw engine::InputError(o.where + "/track_id: must be an integer");
    x.track_id = id.get<int>();
    x.threat = o.Bool("threat");
    x.tracked = o.Bool("tracked");
    c.objects.push_back(x);
  }
  return c;
}

nlohmann::ordered_json OutputBits(const engine::AvoiderOutput* out) {
  if (!out) return nullptr;
  return {{"velocity_mps", {Hex(out->velocity_mps.x()), Hex(out->velocity_mps.y())}},
          {"altitude_m", Hex(out->altitude_m)},
          {"status", std::string(engine::ToString(out->status))}};
}

bool SameOutput(const engine::AvoiderOutput& a, const engine::AvoiderOutput& b) {
  return SameBits(a.velocity_mps.x(), b.velocity_mps.x()) && SameBits(a.velocity_mps.y(), b.velocity_mps.y()) &&
         SameBits(a.altitude_m, b.altitude_m) && a.status == b.status;
}

CaseSize SizeOf(const Lists& lists) {
  CaseSize s;
  s.calls = lists.size();  // a list is worth a call: dropping an empty one shrinks
  for (const std::vector<CaseInput>& l : lists) {
    for (CaseInput c : l) {
      s.calls += 1;
      s.objects += c.objects.size();
      s.flags += c.scan;
      for (const CaseObject& o : c.objects) {
        s.flags += o.threat + o.tracked;
        s.digits += Digits(o.track_id);
      }
      for (const Real& r : RealsOf(c)) s.digits += Digits(*r.value);
    }
  }
  return s;
}

std::string Shrink(Lists& lists, const ShrinkShape& shape, const std::function<std::string(const Lists&)>& fails, int budget) {
  std::string why = fails(lists);
  int evaluations = 1;
  // Accepts `candidate` when it is smaller and still fails.
  CaseSize size = SizeOf(lists);
  auto attempt = [&](Lists candidate) {
    const CaseSize smaller = SizeOf(candidate);
    if (evaluations >= budget || !(smaller < size)) return false;
    ++evaluations;
    std::string reason = fails(candidate);
    if (reason.empty()) return false;
    lists = std::move(candidate);
    size = smaller;
    why = std::move(reason);
    return true;
  };
  for (bool progress = true; progress && evaluations < budget;) {
    progress = false;
    // No scans anywhere: cheap to try, and it makes every later evaluation cheaper.
    {
      Lists c = lists;
      for (auto& l : c) {
        for (CaseInput& x : l) x.scan = false;
      }
      progress |= attempt(std::move(c));
    }
    // Whole lists, then runs of calls (halves down to single calls, from the end).
    for (std::size_t i = 0; i + shape.fixed_lists < lists.size();) {
      Lists c = lists;
      c.erase(c.begin() + static_cast<std::ptrdiff_t>(i));
      if (attempt(std::move(c))) {
        progress = true;
      } else {
        ++i;
      }
    }
    for (std::size_t li = 0; li < lists.size(); ++li) {
      for (std::size_t chunk = std::max<std::size_t>(1, lists[li].size() / 2); chunk >= 1; chunk /= 2) {
        for (std::size_t end = lists[li].size(); end >= chunk && end > 0;) {
          Lists c = lists;
          auto& l = c[li];
          l.erase(l.begin() + static_cast<std::ptrdiff_t>(end - chunk), l.begin() + static_cast<std::ptrdiff_t>(end));
          if (attempt(std::move(c))) {
            progress = true;
            end = std::min(end - chunk, lists[li].size());
          } else {
            end -= chunk;
          }
        }
        if (chunk == 1) break;
      }
    }
    // A long list: every call made a copy of one of them (the last, then the first).
    for (std::size_t li = 0; li < lists.size(); ++li) {
      if (lists[li].size() < 2) continue;
      for (const bool last : {true, false}) {
        Lists c = lists;
        const CaseInput one = last ? c[li].back() : c[li].front();
        std::fill(c[li].begin(), c[li].end(), one);
        progress |= attempt(std::move(c));
      }
    }
    // Objects, then flags, then numbers: call by call in short lists; in long ones (more than
    // kEach calls), the same edit to every call at once, so that a shrink costs the same
    // whatever the length.
    constexpr std::size_t kEach = 8;
    for (std::size_t li = 0; li < lists.size(); ++li) {
      const bool each = lists[li].size() <= kEach;
      const std::size_t n = each ? lists[li].size() : std::min<std::size_t>(1, lists[li].size());
      for (std::size_t ci = 0; ci < n; ++ci) {
        // Applies edit(call) to call ci, or to every call of a long list.
        auto edit = [&](auto&& change) {
          Lists c = lists;
          if (each) {
            change(c[li][ci]);
          } else {
            for (CaseInput& x : c[li]) change(x);
          }
          return attempt(std::move(c));
        };
        for (std::size_t oi = lists[li][ci].objects.size(); oi-- > 0;) {
          progress |= edit([oi](CaseInput& x) {
            if (oi < x.objects.size()) x.objects.erase(x.objects.begin() + static_cast<std::ptrdiff_t>(oi));
          });
        }
        // The scene moved so that the UAV is at the origin (every distance kept).
        progress |= edit([](CaseInput& x) {
          const Vector2d shift = x.uav_position_m;
          x.uav_position_m = Vector2d::Zero();
          for (CaseObject& o : x.objects) o.position_m -= shift;
        });
        progress |= edit([](CaseInput& x) { x.scan = false; });
        for (std::size_t oi = 0; oi < lists[li][ci].objects.size(); ++oi) {
          progress |= edit([oi](CaseInput& x) {
            if (oi < x.objects.size()) x.objects[oi].tracked = false;
          });
          progress |= edit([oi](CaseInput& x) {
            if (oi < x.objects.size()) x.objects[oi].threat = false;
          });
        }
        const std::size_t reals = RealsOf(lists[li][ci]).size();
        for (std::size_t ri = 0; ri < reals; ++ri) {
          const Real r = RealsOf(lists[li][ci])[ri];
          const std::size_t digits = Digits(*r.value);
          // 0, then the value to 1, 2, … significant digits (in a long list, each call's own).
          for (int p = 0; p < static_cast<int>(digits); ++p) {
            const double v = p == 0 ? 0.0 : RoundTo(*r.value, p);
            if (Digits(v) >= digits || (r.lo_open ? !(v > r.lo) : !(v >= r.lo))) continue;
            const bool accepted = edit([ri, p, &r](CaseInput& x) {
              std::vector<Real> xs = RealsOf(x);
              if (ri >= xs.size()) return;
              const double w = p == 0 ? 0.0 : RoundTo(*xs[ri].value, p);
              if (r.lo_open ? w > r.lo : w >= r.lo) *xs[ri].value = w;
            });
            if (accepted) {
              progress = true;
              break;
            }
          }
        }
        for (std::size_t oi = 0; oi < lists[li][ci].objects.size(); ++oi) {
          const int id = lists[li][ci].objects[oi].track_id;
          for (int v = 1; v < id && Digits(v) < Digits(id); v = v < 10 ? v + 1 : v * 10) {
            const bool accepted = edit([oi, v](CaseInput& x) {
              if (oi >= x.objects.size()) return;
              for (const CaseObject& o : x.objects) {
                if (o.track_id == v) return;  // ids stay unique
              }
              x.objects[oi].track_id = v;
            });
            if (accepted) {
              progress = true;
              break;
            }
          }
        }
      }
    }
  }
  return why;
}

}  // namespace saa::avoiders::conformance
