#include "sampler/sampler.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "engine/angles.h"
#include "engine/config_reader.h"
#include "engine/rng.h"

namespace saa::sampler {

using engine::ConfigError;
using engine::config_internal::Any;
using engine::config_internal::Between;
using engine::config_internal::FailAt;
using engine::config_internal::Ge;
using engine::config_internal::Gt;
using engine::config_internal::ObjectReader;
using engine::config_internal::Rule;
using nlohmann::json;
using nlohmann::ordered_json;

namespace {

constexpr double kPi = std::numbers::pi;

void ReadRange(ObjectReader& r, std::string_view key, Range& v, Rule rule, std::string_view doc, bool integer = false) {
  r.Document(key, integer ? "count_range" : "range", json::array({v.lo, v.hi}), doc, rule);
  const json* x = r.Find(key);
  if (!x) return;
  const bool shape = x->is_array() && x->size() == 2 && (*x)[0].is_number() && (*x)[1].is_number();
  if (!shape) r.Fail(key, *x, "must be an array [lo, hi] of two numbers");
  const Range d{(*x)[0].get<double>(), (*x)[1].get<double>()};
  if (!rule.Holds(d.lo) || !rule.Holds(d.hi)) r.Fail(key, *x, "both ends " + rule.Describe());
  if (d.lo > d.hi) r.Fail(key, *x, "must have lo <= hi");
  if (integer && (d.lo != std::floor(d.lo) || d.hi != std::floor(d.hi))) r.Fail(key, *x, "must be whole numbers");
  v = d;
}

ordered_json RangeJson(const Range& r) { return {r.lo, r.hi}; }

// Sequential uniform draws from one stream of encounter k.
class Draws {
 public:
  Draws(std::uint64_t seed, std::uint64_t k, engine::Stream s) : rng_(seed, k, s) {}
  double Uniform() {
    if (used_ == 4) words_ = rng_.Words(0, block_++), used_ = 0;
    return engine::UniformOpen01(words_[used_++]);
  }
  double In(const Range& r) { return r.lo + (r.hi - r.lo) * Uniform(); }
  int Count(const Range& r) {
    const int n = static_cast<int>(std::floor(r.lo + (r.hi - r.lo + 1.0) * Uniform()));
    return std::min(n, static_cast<int>(r.hi));
  }

 private:
  engine::CounterRng rng_;
  r123::Philox4x64::ctr_type words_{};
  int used_ = 4;
  std::uint64_t block_ = 0;
};

Eigen::Vector2d Heading(double rad) { return {std::cos(rad), std::sin(rad)}; }

}  // namespace

CampaignConfig DefaultCampaign() { return CampaignConfig{}; }

CampaignConfig CampaignFromJson(const json& j, const std::string& file) {
  if (!j.is_object()) FailAt(file, "", j, "must be an object");
  CampaignConfig c;
  json base = j;
  base.erase("campaign");
  c.base = engine::ConfigFromJson(base, file);
  static const json kEmpty = json::object();
  const auto it = j.find("campaign");
  ObjectReader(j, file, "")
      .Document("campaign", "object", json(json::value_t::discarded),
                "a campaign file: which encounters to fly, which avoiders, drawn from which distribution");
  ObjectReader r(it != j.end() ? *it : kEmpty, file, "/campaign");
  r.Unsigned("encounters", c.encounters, "encounters in this run: first … first + encounters − 1",
             Between(1, static_cast<double>(kMaxEncounters)));
  r.Unsigned("first", c.first, "first encounter index: any range runs alone");
  if (c.first > std::numeric_limits<std::uint64_t>::max() - c.encounters) {
    r.Fail("first", c.first, "first + encounters must not pass 2^64 - 1");
  }
  r.Unsigned("seed", c.seed, "campaign seed: encounter k depends only on (seed, k)");
  {
    json names = json::array();
    for (const std::string& n : c.avoiders) names.push_back(n);
    r.Document("avoiders", "array", names, "avoiders flown on the same encounters with the same noise (paired)", Any(), "string");
    r.Document("inject_divergence", "array", json::array(), "encounter indices forced to diverge: tests the accounting", Any(),
               "unsigned");
  }
  if (const json* a = r.Find("avoiders")) {
    if (!a->is_array() || a->empty()) r.Fail("avoiders", *a, "must be a non-empty array of avoider names");
    c.avoiders.clear();
    for (const json& name : *a) {
      if (!name.is_string()) r.Fail("avoiders", *a, "must be a non-empty array of avoider names");
      if (std::find(c.avoiders.begin(), c.avoiders.end(), name.get<std::string>()) != c.avoiders.end()) {
        r.Fail("avoiders", *a, "must not name an avoider twice");
      }
      c.avoiders.push_back(name.get<std::string>());
    }
  }
  r.Integer("block_size", c.block_size, Between(1, kMaxBlockSize), "encounters per parallel block and journal line");
  if (const json* inj = r.Find("inject_divergence")) {
    if (!inj->is_array()) r.Fail("inject_divergence", *inj, "must be an array of encounter indices");
    for (const json& k : *inj) {
      if (!k.is_number_unsigned()) r.Fail("inject_divergence", *inj, "must be an array of encounter indices");
      c.inject_divergence.push_back(k.get<std::uint64_t>());
    }
  }
  {
    ObjectReader d = r.Child("distribution", "the encounter distribution");
    EncounterDistribution& x = c.distribution;
    d.Number("duration_s", x.duration_s, {0.0, engine::kMaxDurationS, true, false}, "simulated time of every encounter");
    ReadRange(d, "uav_speed_mps", x.uav_speed_mps, Ge(0.0), "the pilot's speed; the UAV starts at the origin heading north");
    ReadRange(d, "moving_objects", x.moving_objects, Between(0, 64), "how many moving objects (whole numbers)", true);
    ReadRange(d, "time_to_cpa_s", x.time_to_cpa_s, Ge(0.0),
              "when a threatening object reaches its closest point of approach (CPA) to the pilot's intended path");
    ReadRange(d, "miss_distance_m", x.miss_distance_m, Ge(0.0), "centre-to-centre distance at CPA, for threatening objects");
    ReadRange(d, "approach_bearing_deg", x.approach_bearing_deg, Between(-180.0, 180.0),
              "where an object comes from (0: dead ahead)");
    ReadRange(d, "object_speed_mps", x.object_speed_mps, Ge(0.0), "moving objects' speed");
    ReadRange(d, "radius_m", x.radius_m, Gt(0.0), "moving objects' radius");
    d.Number("non_threatening_share", x.non_threatening_share, Between(0.0, 1.0),
             "share of objects that pass clear, with a miss drawn from non_threatening_miss_m");
    ReadRange(d, "non_threatening_miss_m", x.non_threatening_miss_m, Ge(0.0), "the miss distance of objects that pass clear");
    d.Number("maneuvering_share", x.maneuvering_share, Between(0.0, 1.0),
             "share of moving objects that turn and change speed (their CPA is then nominal)");
    ReadRange(d, "turn_rate_deg_s", x.turn_rate_deg_s, Between(-360.0, 360.0), "turn rate of manoeuvring objects");
    ReadRange(d, "acceleration_mps2", x.acceleration_mps2, Between(-20.0, 20.0),
              "along-track acceleration of manoeuvring objects");
    ReadRange(d, "static_obstacles", x.static_obstacles, Between(0, 64),
              "how many static obstacles (poles) ahead along the path (whole numbers)", true);
    ReadRange(d, "static_radius_m", x.static_radius_m, Gt(0.0), "static obstacles' radius");
    d.Number("static_corridor_length_m", x.static_corridor_length_m, Gt(0.0),
             "static obstacles lie within this distance ahead along the path …");
    d.Number("static_corridor_half_width_m", x.static_corridor_half_width_m, Ge(0.0), "… and within this distance of it");
    d.Number("clear_start_m", x.clear_start_m, Ge(0.0), "… and no closer than this to the start");
    {
      ObjectReader p = d.Child("pilot", "pilot-model weights (normalised when drawn)");
      p.Number("constant", x.pilot.constant, Ge(0.0), "one command for the whole flight");
      p.Number("heading_changes", x.pilot.heading_changes, Ge(0.0),
               "turns by heading_change_deg every heading_change_interval_s");
      p.Number("careless", x.pilot.careless, Ge(0.0), "steers straight at the first static obstacle (constant if none)");
      p.Finish();
      if (x.pilot.constant + x.pilot.heading_changes + x.pilot.careless <= 0.0) {
        p.Fail("constant", x.pilot.constant, "the pilot-model weights must not all be zero");
      }
    }
    ReadRange(d, "heading_change_interval_s", x.heading_change_interval_s, Gt(0.0),
              "time between a turning pilot's heading changes");
    ReadRange(d, "heading_change_deg", x.heading_change_deg, Between(-180.0, 180.0), "a turning pilot's heading change");
    ReadRange(d, "lidar_noise_scale", x.lidar_noise_scale, Ge(0.0), "multiplies the base config's LIDAR range σ");
    d.Finish();
    if (x.static_corridor_length_m <= x.clear_start_m && x.static_obstacles.hi > 0) {
      d.Fail("static_corridor_length_m", x.static_corridor_length_m, "must exceed clear_start_m");
    }
  }
  r.Finish();
  return c;
}

CampaignConfig LoadCampaign(const std::string& path) { return CampaignFromJson(engine::ReadConfigJson(path), path); }

ordered_json CampaignToJson(const CampaignConfig& c) {
  const EncounterDistribution& x = c.distribution;
  ordered_json out = engine::ConfigToJson(c.base);
  ordered_json campaign = {
      {"encounters", c.encounters},
      {"first", c.first},
      {"seed", c.seed},
      {"avoiders", c.avoiders},
      {"block_size", c.block_size},
      {"inject_divergence", c.inject_divergence},
      {"distribution",
       {{"duration_s", x.duration_s},
        {"uav_speed_mps", RangeJson(x.uav_speed_mps)},
        {"moving_objects", RangeJson(x.moving_objects)},
        {"time_to_cpa_s", RangeJson(x.time_to_cpa_s)},
        {"miss_distance_m", RangeJson(x.miss_distance_m)},
        {"approach_bearing_deg", RangeJson(x.approach_bearing_deg)},
        {"object_speed_mps", RangeJson(x.object_speed_mps)},
        {"radius_m", RangeJson(x.radius_m)},
        {"non_threatening_share", x.non_threatening_share},
        {"non_threatening_miss_m", RangeJson(x.non_threatening_miss_m)},
        {"maneuvering_share", x.maneuvering_share},
        {"turn_rate_deg_s", RangeJson(x.turn_rate_deg_s)},
        {"acceleration_mps2", RangeJson(x.acceleration_mps2)},
        {"static_obstacles", RangeJson(x.static_obstacles)},
        {"static_radius_m", RangeJson(x.static_radius_m)},
        {"static_corridor_length_m", x.static_corridor_length_m},
        {"static_corridor_half_width_m", x.static_corridor_half_width_m},
        {"clear_start_m", x.clear_start_m},
        {"pilot", {{"constant", x.pilot.constant}, {"heading_changes", x.pilot.heading_changes}, {"careless", x.pilot.careless}}},
        {"heading_change_interval_s", RangeJson(x.heading_change_interval_s)},
        {"heading_change_deg", RangeJson(x.heading_change_deg)},
        {"lidar_noise_scale", RangeJson(x.lidar_noise_scale)}}}};
  ordered_json result = {{"campaign", campaign}};
  for (const auto& [key, value] : out.items()) result[key] = value;
  return result;
}

namespace {

// Draws encounter k; `intended` (optional) receives each moving object's CPA.
engine::Config Sample(const CampaignConfig& c, std::uint64_t k, std::vector<IntendedCpa>* intended) {
  const EncounterDistribution& x = c.distribution;
  engine::Config e = c.base;
  e.sim.seed = c.seed;
  e.sim.encounter = k;
  e.scenario.duration_s = x.duration_s;
  e.scenario.objects.clear();
  Draws geo(c.seed, k, engine::Stream::kGeometry);
  Draws pilot(c.seed, k, engine::Stream::kPilot);

  const double speed = geo.In(x.uav_speed_mps);
  // Static obstacles ahead along the intended path (north), clear of the start.
  const int n_static = geo.Count(x.static_obstacles);
  for (int i = 0; i < n_static; ++i) {
    const double radius = geo.In(x.static_radius_m);
    const double along = geo.In({x.clear_start_m + radius, x.static_corridor_length_m});
    const double lateral = geo.In({-x.static_corridor_half_width_m, x.static_corridor_half_width_m});
    e.scenario.objects.push_back({{along, lateral}, {0.0, 0.0}, radius});
  }

  // The pilot.
  const double total = x.pilot.constant + x.pilot.heading_changes + x.pilot.careless;
  const double pick = pilot.Uniform() * total;
  double course = 0.0;
  engine::PilotConfig& p = e.scenario.pilot;
  if (pick >= x.pilot.constant + x.pilot.heading_changes && n_static > 0) {
    // Careless: straight at the first static obstacle.
    const Eigen::Vector2d target = e.scenario.objects.front().position_m;
    course = std::atan2(target.y(), target.x());
    p.model = engine::PilotModel::kConstant;
    p.velocity_mps = speed * Heading(course);
  } else if (pick >= x.pilot.constant && pick < x.pilot.constant + x.pilot.heading_changes) {
    p.model = engine::PilotModel::kSchedule;
    p.steps = {{0.0, speed * Heading(0.0)}};
    double t = pilot.In(x.heading_change_interval_s), heading = 0.0;
    while (t < x.duration_s) {
      heading += engine::DegToRad(pilot.In(x.heading_change_deg));
      p.steps.push_back({t, speed * Heading(heading)});
      t += pilot.In(x.heading_change_interval_s);
    }
  } else {
    p.model = engine::PilotModel::kConstant;
    p.velocity_mps = speed * Heading(0.0);
  }
  const Eigen::Vector2d v_cmd = speed * Heading(course);
  e.scenario.uav.position_m = Eigen::Vector2d::Zero();
  e.scenario.uav.velocity_mps = v_cmd;
  e.scenario.uav.yaw_deg = engine::RadToDeg(course);

  // Moving objects from their CPA with the intended straight path p(t) = v_cmd t.
  const int n_moving = geo.Count(x.moving_objects);
  for (int i = 0; i < n_moving; ++i) {
    const bool threatening = geo.Uniform() >= x.non_threatening_share;
    const double t_cpa = geo.In(x.time_to_cpa_s);
    const double miss = threatening ? geo.In(x.miss_distance_m) : geo.In(x.non_threatening_miss_m);
    const double side = geo.Uniform() < 0.5 ? -1.0 : 1.0;
    const double bearing = engine::DegToRad(geo.In(x.approach_bearing_deg));
    const double object_speed = geo.In(x.object_speed_mps);
    const double radius = geo.In(x.radius_m);
    const Eigen::Vector2d v_obj = object_speed * Heading(course + bearing + kPi);  // coming from `bearing`
    Eigen::Vector2d v_rel = v_obj - v_cmd;
    if (v_rel.norm() < 1e-6) v_rel = Heading(course + bearing + kPi) * 1e-6;
    const Eigen::Vector2d n = Eigen::Vector2d(-v_rel.y(), v_rel.x()).normalized();
    // At t_cpa the relative position is perpendicular to v_rel with length `miss`.
    const Eigen::Vector2d p_obj0 = v_cmd * t_cpa + side * miss * n - v_obj * t_cpa;
    engine::ObjectConfig object{p_obj0, v_obj, radius};
    if (geo.Uniform() < x.maneuvering_share) {
      object.turn_rate_deg_s = geo.In(x.turn_rate_deg_s);
      object.acceleration_mps2 = geo.In(x.acceleration_mps2);
    }
    e.scenario.objects.push_back(object);
    if (intended) intended->push_back({t_cpa, miss});
  }

  const double noise = geo.In(x.lidar_noise_scale);
  e.perception.lidar.noise_sigma_near_m *= noise;
  e.perception.lidar.noise_sigma_far_m *= noise;
  if (std::find(c.inject_divergence.begin(), c.inject_divergence.end(), k) != c.inject_divergence.end()) {
    // A diverging run on demand: start at rest so the first acceleration tilts the vehicle, and
    // count any tilt at all as a tumble.
    e.scenario.uav.velocity_mps = Eigen::Vector2d::Zero();
    e.sim.max_attitude_deg = 0.01;
  }
  return e;
}

}  // namespace

engine::Config SampleEncounter(const CampaignConfig& c, std::uint64_t k) { return Sample(c, k, nullptr); }

std::vector<IntendedCpa> IntendedGeometry(const CampaignConfig& c, std::uint64_t k) {
  std::vector<IntendedCpa> out;
  Sample(c, k, &out);
  return out;
}

}  // namespace saa::sampler
