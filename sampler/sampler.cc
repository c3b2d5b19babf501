#include "sampler/sampler.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cmath>
#include <limits>
#include <numbers>

#include "engine/angles.h"
#include "engine/settings.h"
#include "engine/rng.h"

namespace saa::sampler {

using engine::ConfigError;
using engine::settings::Any;
using engine::settings::Between;
using engine::settings::FailAt;
using engine::settings::Ge;
using engine::settings::Gt;
using engine::settings::SettingsReader;
using engine::settings::Rule;
using nlohmann::json;
using nlohmann::ordered_json;

namespace {

constexpr double kPi = std::numbers::pi;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

ordered_json DistJson(const Dist& d) {
  switch (d.kind) {
    case Dist::Kind::kUniform: return {d.lo, d.hi};
    case Dist::Kind::kNormal: return {{"normal", {d.a, d.b}}, {"within", {d.lo, d.hi}}};
    case Dist::Kind::kLognormal: return {{"lognormal", {d.a, d.b}}, {"within", {d.lo, d.hi}}};
  }
  return nullptr;
}

ordered_json CountJson(const CountDist& d) {
  if (d.weights.empty()) return {d.lo, d.hi};
  return {{"from", d.lo}, {"weights", d.weights}};
}

bool IsPair(const json& x) { return x.is_array() && x.size() == 2 && x[0].is_number() && x[1].is_number(); }

// A continuous distribution: [lo, hi] (uniform), {"uniform": [lo, hi]}, or {"normal": [mean, sd],
// "within": [lo, hi]} / {"lognormal": [median, sigma], "within": [lo, hi]} (truncated to within).
void ReadDist(SettingsReader& r, std::string_view key, Dist& v, Rule rule, std::string_view doc) {
  r.Document(key, "distribution", DistJson(v), doc, rule);
  const json* x = r.Find(key);
  if (!x) return;
  const char* shape =
      "must be [lo, hi] (uniform), {\"uniform\": [lo, hi]}, {\"normal\": [mean, sd], \"within\": [lo, hi]} or "
      "{\"lognormal\": [median, sigma], \"within\": [lo, hi]}";
  Dist d;
  if (IsPair(*x)) {
    d.lo = (*x)[0].get<double>(), d.hi = (*x)[1].get<double>();
  } else if (x->is_object() && x->size() == 1 && x->contains("uniform") && IsPair(x->at("uniform"))) {
    d.lo = x->at("uniform")[0].get<double>(), d.hi = x->at("uniform")[1].get<double>();
  } else if (x->is_object() && x->size() == 2 && x->contains("within") && IsPair(x->at("within")) &&
             ((x->contains("normal") && IsPair(x->at("normal"))) || (x->contains("lognormal") && IsPair(x->at("lognormal"))))) {
    const bool normal = x->contains("normal");
    const json& p = x->at(normal ? "normal" : "lognormal");
    d.kind = normal ? Dist::Kind::kNormal : Dist::Kind::kLognormal;
    d.a = p[0].get<double>(), d.b = p[1].get<double>();
    d.lo = x->at("within")[0].get<double>(), d.hi = x->at("within")[1].get<double>();
    if (!(d.b > 0.0)) r.Fail(key, *x, normal ? "must have sd > 0" : "must have sigma > 0");
    if (!normal && !(d.a > 0.0)) r.Fail(key, *x, "must have median > 0");
    if (!normal && d.lo < 0.0) r.Fail(key, *x, "a lognormal must lie within [lo, hi] with lo >= 0");
    if (!(d.lo < d.hi)) r.Fail(key, *x, "must have within lo < hi");
    const double m = normal ? d.a : std::log(d.a);
    const double lo = normal ? d.lo : (d.lo > 0.0 ? std::log(d.lo) : -INFINITY), hi = normal ? d.hi : std::log(d.hi);
    if (!(NormalCdf((hi - m) / d.b) - NormalCdf((lo - m) / d.b) > 1e-12)) {
      r.Fail(key, *x, "must put probability on within [lo, hi] (it lies too far in the tail)");
    }
  } else {
    r.Fail(key, *x, shape);
  }
  if (!std::isfinite(d.lo) || !std::isfinite(d.hi)) r.Fail(key, *x, "must have finite ends");
  if (!rule.Holds(d.lo) || !rule.Holds(d.hi)) r.Fail(key, *x, "both ends " + rule.Describe());
  if (d.lo > d.hi) r.Fail(key, *x, "must have lo <= hi");
  v = d;
}

// A count: [lo, hi] whole numbers (uniform) or {"from": lo, "weights": [w_lo, w_lo+1, …]}.
void ReadCount(SettingsReader& r, std::string_view key, CountDist& v, Rule rule, std::string_view doc) {
  r.Document(key, "count_distribution", CountJson(v), doc, rule);
  const json* x = r.Find(key);
  if (!x) return;
  CountDist d;
  if (IsPair(*x)) {
    d.lo = (*x)[0].get<double>(), d.hi = (*x)[1].get<double>();
  } else if (x->is_object() && x->size() == 2 && x->contains("from") && x->at("from").is_number() &&
             x->contains("weights") && x->at("weights").is_array() && !x->at("weights").empty()) {
    d.lo = x->at("from").get<double>();
    double total = 0.0;
    for (const json& w : x->at("weights")) {
      if (!w.is_number() || !(w.get<double>() >= 0.0) || !std::isfinite(w.get<double>())) {
        r.Fail(key, *x, "weights must be finite numbers >= 0");
      }
      d.weights.push_back(w.get<double>());
      total += w.get<double>();
    }
    if (!(total > 0.0)) r.Fail(key, *x, "weights must not all be zero");
    d.hi = d.lo + static_cast<double>(d.weights.size()) - 1.0;
  } else {
    r.Fail(key, *x, "must be [lo, hi] (whole numbers, uniform) or {\"from\": lo, \"weights\": [w_lo, …]}");
  }
  if (!rule.Holds(d.lo) || !rule.Holds(d.hi)) r.Fail(key, *x, "all counts " + rule.Describe());
  if (d.lo > d.hi) r.Fail(key, *x, "must have lo <= hi");
  if (d.lo != std::floor(d.lo) || d.hi != std::floor(d.hi)) r.Fail(key, *x, "must be whole numbers");
  v = d;
}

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
  SettingsReader(j, file, "")
      .Document("campaign", "object", json(json::value_t::discarded),
                "a campaign file: which encounters to fly, which avoiders, drawn from which distribution");
  SettingsReader r(it != j.end() ? *it : kEmpty, file, "/campaign");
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
  r.Number("near_miss_m", c.near_miss_m, Gt(0.0),
           "a run that stays clear by less than this is a near miss (0 <= min R_d < near_miss_m), counted beside collisions");
  if (const json* inj = r.Find("inject_divergence")) {
    if (!inj->is_array()) r.Fail("inject_divergence", *inj, "must be an array of encounter indices");
    for (const json& k : *inj) {
      if (!k.is_number_unsigned()) r.Fail("inject_divergence", *inj, "must be an array of encounter indices");
      c.inject_divergence.push_back(k.get<std::uint64_t>());
    }
  }
  {
    SettingsReader d = r.Child("distribution", "the encounter distribution");
    EncounterDistribution& x = c.distribution;
    d.Number("duration_s", x.duration_s, {0.0, engine::kMaxDurationS, true, false}, "simulated time of every encounter");
    ReadDist(d, "uav_speed_mps", x.uav_speed_mps, Ge(0.0), "the pilot's speed; the UAV starts at the origin heading north");
    ReadCount(d, "moving_objects", x.moving_objects, Between(0, 64), "how many moving objects");
    ReadDist(d, "time_to_cpa_s", x.time_to_cpa_s, Ge(0.0),
              "when a threatening object reaches its closest point of approach (CPA) to the pilot's intended path");
    ReadDist(d, "miss_distance_m", x.miss_distance_m, Ge(0.0), "centre-to-centre distance at CPA, for threatening objects");
    ReadDist(d, "approach_bearing_deg", x.approach_bearing_deg, Between(-180.0, 180.0),
              "where an object comes from (0: dead ahead)");
    ReadDist(d, "object_speed_mps", x.object_speed_mps, Ge(0.0), "moving objects' speed");
    ReadDist(d, "radius_m", x.radius_m, Gt(0.0), "moving objects' radius");
    d.Document("object_classes", "array", json::array(),
               "classes of moving object, each {name, weight, speed_mps, radius_m}: when given, each object is first "
               "given a class (by weight), whose speed and radius replace object_speed_mps and radius_m",
               Any(), "object");
    if (const json* classes = d.Find("object_classes")) {
      if (!classes->is_array()) d.Fail("object_classes", *classes, "must be an array of objects");
      for (std::size_t i = 0; i < classes->size(); ++i) {
        SettingsReader o((*classes)[i], d.file(), d.Pointer("object_classes") + "/" + std::to_string(i));
        ObjectClass oc;
        oc.name = "class " + std::to_string(i);
        o.Document("name", "string", oc.name, "the class's name, as x labels it");
        if (const json* name = o.Find("name")) {
          if (!name->is_string() || name->get<std::string>().empty()) o.Fail("name", *name, "must be a non-empty string");
          oc.name = name->get<std::string>();
          if (oc.name.size() > engine::kMaxLabelLength) {
            o.Fail("name", *name,
                   "must be at most " + std::to_string(engine::kMaxLabelLength) + " bytes long (it labels objects)");
          }
          if (oc.name == "static" || oc.name == "moving") {
            o.Fail("name", *name, "must not be \"static\" or \"moving\": those label the unclassed objects");
          }
        }
        o.Number("weight", oc.weight, Ge(0.0), "the class's share (normalised)");
        ReadDist(o, "speed_mps", oc.speed_mps, Ge(0.0), "the class's speed");
        ReadDist(o, "radius_m", oc.radius_m, Gt(0.0), "the class's radius");
        o.Finish();
        for (const ObjectClass& other : x.object_classes) {
          if (other.name == oc.name) o.Fail("name", oc.name, "must differ from every other class's name");
        }
        x.object_classes.push_back(oc);
      }
      double total = 0.0;
      for (const ObjectClass& oc : x.object_classes) total += oc.weight;
      if (!x.object_classes.empty() && !(total > 0.0)) d.Fail("object_classes", *classes, "class weights must not all be zero");
      for (const char* replaced : {"object_speed_mps", "radius_m"}) {
        if (!x.object_classes.empty() && d.Find(replaced)) {
          d.Fail(replaced, *d.Find(replaced), "must not be given with object_classes, whose speeds and radii replace it");
        }
      }
    }
    d.Number("non_threatening_share", x.non_threatening_share, Between(0.0, 1.0),
             "share of objects that pass clear, with a miss drawn from non_threatening_miss_m");
    ReadDist(d, "non_threatening_miss_m", x.non_threatening_miss_m, Ge(0.0), "the miss distance of objects that pass clear");
    d.Number("maneuvering_share", x.maneuvering_share, Between(0.0, 1.0),
             "share of moving objects that turn and change speed (their CPA is then nominal)");
    ReadDist(d, "turn_rate_deg_s", x.turn_rate_deg_s, Between(-360.0, 360.0), "turn rate of manoeuvring objects");
    ReadDist(d, "acceleration_mps2", x.acceleration_mps2, Between(-20.0, 20.0),
              "along-track acceleration of manoeuvring objects");
    ReadCount(d, "static_obstacles", x.static_obstacles, Between(0, 64),
              "how many static obstacles (poles) ahead along the path");
    ReadDist(d, "static_radius_m", x.static_radius_m, Gt(0.0), "static obstacles' radius");
    d.Number("static_corridor_length_m", x.static_corridor_length_m, Gt(0.0),
             "static obstacles lie within this distance ahead along the path …");
    d.Number("static_corridor_half_width_m", x.static_corridor_half_width_m, Ge(0.0), "… and within this distance of it");
    d.Number("clear_start_m", x.clear_start_m, Ge(0.0), "… and no closer than this to the start");
    {
      SettingsReader p = d.Child("pilot", "pilot-model weights (normalised when drawn)");
      p.Number("constant", x.pilot.constant, Ge(0.0), "one command for the whole flight");
      p.Number("heading_changes", x.pilot.heading_changes, Ge(0.0),
               "turns by heading_change_deg every heading_change_interval_s");
      p.Number("careless", x.pilot.careless, Ge(0.0), "steers straight at the first static obstacle (constant if none)");
      p.Finish();
      if (x.pilot.constant + x.pilot.heading_changes + x.pilot.careless <= 0.0) {
        p.Fail("constant", x.pilot.constant, "the pilot-model weights must not all be zero");
      }
    }
    ReadDist(d, "heading_change_interval_s", x.heading_change_interval_s, Gt(0.0),
              "time between a turning pilot's heading changes");
    ReadDist(d, "heading_change_deg", x.heading_change_deg, Between(-180.0, 180.0), "a turning pilot's heading change");
    ReadDist(d, "lidar_noise_scale", x.lidar_noise_scale, Ge(0.0), "multiplies the base config's LIDAR range σ");
    d.Document("family", "array", json::array(),
               "a scenario family instead of the encounter geometry above: the base config's scenario with only these objects' "
               "speed and heading drawn, each {object, speed_mps, heading_deg}",
               Any(), "object");
    if (const json* family = d.Find("family")) {
      if (!family->is_array()) d.Fail("family", *family, "must be an array of objects");
      for (std::size_t i = 0; i < family->size(); ++i) {
        SettingsReader o((*family)[i], d.file(), d.Pointer("family") + "/" + std::to_string(i));
        ObjectVariation v;
        o.Integer("object", v.object, Between(0, 1e6), "the varied object's index in the base scenario's objects");
        ReadDist(o, "speed_mps", v.speed_mps, Ge(0.0), "its speed");
        ReadDist(o, "heading_deg", v.heading_deg, Between(-360.0, 360.0),
                 "its direction of travel, in degrees clockwise seen from above, from north (+x) towards east (+y)");
        o.Finish();
        if (v.object >= static_cast<int>(c.base.scenario.objects.size())) {
          o.Fail("object", v.object, "must index one of the base scenario's " + std::to_string(c.base.scenario.objects.size()) +
                                         " object(s)");
        }
        for (const ObjectVariation& other : x.family) {
          if (other.object == v.object) o.Fail("object", v.object, "must not vary an object twice");
        }
        x.family.push_back(v);
      }
    }
    d.Finish();
    if (x.static_corridor_length_m <= x.clear_start_m + x.static_radius_m.hi && x.static_obstacles.hi > 0) {
      d.Fail("static_corridor_length_m", x.static_corridor_length_m,
             "must exceed clear_start_m + the largest static_radius_m (" + Num(x.clear_start_m + x.static_radius_m.hi) + ")");
    }
    if (MaxHeadingChanges(x) > kMaxHeadingChanges) {
      d.Fail("heading_change_interval_s", DistJson(x.heading_change_interval_s),
             "must have lo >= duration_s / " + std::to_string(kMaxHeadingChanges + 1) +
                 ": the parameter vector holds at most " + std::to_string(kMaxHeadingChanges) + " heading changes");
    }
  }
  r.Document("x", "parameters", json(json::value_t::discarded),
             "a point of the encounter model {component: value}, as saa sample prints it: every encounter is built from "
             "it instead of drawn (the noise still depends on (seed, k))");
  if (const json* given = r.Find("x")) c.x = ParametersFromJson(ModelLayout(c.distribution), *given, file, r.Pointer("x"));
  r.Finish();
  if (!c.x.empty()) (void)EncounterFromValues(c, c.first, c.x, file);  // every value within its support, now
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
      {"near_miss_m", c.near_miss_m},
      {"inject_divergence", c.inject_divergence},
      {"distribution",
       {{"duration_s", x.duration_s},
        {"uav_speed_mps", DistJson(x.uav_speed_mps)},
        {"moving_objects", CountJson(x.moving_objects)},
        {"time_to_cpa_s", DistJson(x.time_to_cpa_s)},
        {"miss_distance_m", DistJson(x.miss_distance_m)},
        {"approach_bearing_deg", DistJson(x.approach_bearing_deg)},
        {"object_speed_mps", DistJson(x.object_speed_mps)},
        {"radius_m", DistJson(x.radius_m)},
        {"non_threatening_share", x.non_threatening_share},
        {"non_threatening_miss_m", DistJson(x.non_threatening_miss_m)},
        {"maneuvering_share", x.maneuvering_share},
        {"turn_rate_deg_s", DistJson(x.turn_rate_deg_s)},
        {"acceleration_mps2", DistJson(x.acceleration_mps2)},
        {"static_obstacles", CountJson(x.static_obstacles)},
        {"static_radius_m", DistJson(x.static_radius_m)},
        {"static_corridor_length_m", x.static_corridor_length_m},
        {"static_corridor_half_width_m", x.static_corridor_half_width_m},
        {"clear_start_m", x.clear_start_m},
        {"pilot", {{"constant", x.pilot.constant}, {"heading_changes", x.pilot.heading_changes}, {"careless", x.pilot.careless}}},
        {"heading_change_interval_s", DistJson(x.heading_change_interval_s)},
        {"heading_change_deg", DistJson(x.heading_change_deg)},
        {"lidar_noise_scale", DistJson(x.lidar_noise_scale)}}}};
  // Written only when used, so the identity (CampaignHash) of older campaigns stays.
  if (!x.family.empty()) {
    ordered_json family = ordered_json::array();
    for (const ObjectVariation& v : x.family) {
      family.push_back({{"object", v.object}, {"speed_mps", DistJson(v.speed_mps)}, {"heading_deg", DistJson(v.heading_deg)}});
    }
    campaign["distribution"]["family"] = family;
  }
  if (!x.object_classes.empty()) {
    ordered_json classes = ordered_json::array();
    for (const ObjectClass& oc : x.object_classes) {
      classes.push_back({{"name", oc.name}, {"weight", oc.weight}, {"speed_mps", DistJson(oc.speed_mps)},
                         {"radius_m", DistJson(oc.radius_m)}});
    }
    ordered_json& dist = campaign["distribution"];
    ordered_json reordered;
    for (const auto& [key, value] : dist.items()) {
      if (key == "object_speed_mps" || key == "radius_m") continue;  // replaced by the classes
      reordered[key] = value;
      if (key == "approach_bearing_deg") reordered["object_classes"] = classes;
    }
    dist = reordered;
  }
  if (!c.x.empty()) {
    ParameterVector given;
    given.values = c.x;
    campaign["x"] = ParametersToJson(ModelLayout(x), given);
  }
  ordered_json result = {{"campaign", campaign}};
  for (const auto& [key, value] : out.items()) result[key] = value;
  return result;
}

namespace {

using Type = Component::Type;
constexpr std::uint64_t kGeo = static_cast<std::uint64_t>(engine::Stream::kGeometry);
constexpr std::uint64_t kPil = static_cast<std::uint64_t>(engine::Stream::kPilot);
constexpr std::uint64_t kSpare = static_cast<std::uint64_t>(engine::Stream::kModelSpare);

// Where each component of x sits in the layout.
struct MovingSlots {
  int cls = -1, threatening = 0, t_cpa = 0, miss = 0, miss_clear = 0, side = 0, bearing = 0, speed = 0, radius = 0,
      maneuvering = 0, turn_rate = 0, acceleration = 0;
};
struct Slots {
  int uav_speed = 0, n_static = 0, pilot_model = 0, n_moving = 0, noise = 0;
  std::vector<std::array<int, 3>> statics;  // radius, along, lateral
  std::vector<int> interval, turn;
  std::vector<MovingSlots> moving;
  std::vector<std::array<int, 2>> family;  // speed, heading
};

std::vector<double> CountPrior(const CountDist& d) {
  const int n = static_cast<int>(d.hi - d.lo) + 1;
  std::vector<double> p(static_cast<std::size_t>(n), 1.0 / n);
  if (!d.weights.empty()) {
    double total = 0.0;
    for (double w : d.weights) total += w;
    for (int i = 0; i < n; ++i) p[static_cast<std::size_t>(i)] = d.weights[static_cast<std::size_t>(i)] / total;
  }
  return p;
}

// A choice among categories with these weights, as thresholds on u·total.
struct Choice {
  std::vector<double> cumulative;
  double total = 1.0;
  std::vector<double> Prior() const {
    std::vector<double> p;
    double prev = 0.0;
    for (double c : cumulative) p.push_back((c - prev) / total), prev = c;
    p.push_back((total - prev) / total);
    return p;
  }
};
Choice Bernoulli(double first_share) { return {{first_share}, 1.0}; }  // category 0 with probability first_share
Choice PilotChoice(const PilotMix& m) {
  return {{m.constant, m.constant + m.heading_changes}, m.constant + m.heading_changes + m.careless};
}
Choice ClassChoice(const std::vector<ObjectClass>& classes) {
  Choice c;
  double acc = 0.0;
  for (std::size_t i = 0; i + 1 < classes.size(); ++i) c.cumulative.push_back(acc += classes[i].weight);
  c.total = acc + classes.back().weight;
  return c;
}

class LayoutBuilder {
 public:
  int Continuous(std::string name) {
    layout.components.push_back({std::move(name), Type::kContinuous, {}, {}});
    return Last();
  }
  int Discrete(std::string name, std::vector<json> labels, std::vector<double> prior) {
    layout.components.push_back({std::move(name), Type::kDiscrete, std::move(labels), std::move(prior)});
    return Last();
  }
  int Count(std::string name, const CountDist& d) {
    std::vector<json> labels;
    for (double v = d.lo; v <= d.hi; v += 1.0) labels.emplace_back(static_cast<int>(v));
    return Discrete(std::move(name), std::move(labels), CountPrior(d));
  }
  Layout layout;

 private:
  int Last() const { return static_cast<int>(layout.components.size()) - 1; }
};

Slots MakeSlots(const EncounterDistribution& x, Layout* layout) {
  LayoutBuilder b;
  Slots s;
  if (!x.family.empty()) {
    for (const ObjectVariation& v : x.family) {
      const std::string at = "objects[" + std::to_string(v.object) + "].";
      s.family.push_back({b.Continuous(at + "speed_mps"), b.Continuous(at + "heading_deg")});
    }
    for (std::size_t i = 0; i < b.layout.components.size(); ++i) b.layout.continuous.push_back(static_cast<int>(i));
    if (layout) *layout = std::move(b.layout);
    return s;
  }
  s.uav_speed = b.Continuous("uav_speed_mps");
  s.n_static = b.Count("static_obstacles", x.static_obstacles);
  for (int i = 0; i < static_cast<int>(x.static_obstacles.hi); ++i) {
    const std::string at = "static[" + std::to_string(i) + "].";
    s.statics.push_back({b.Continuous(at + "radius_m"), b.Continuous(at + "along_m"), b.Continuous(at + "lateral_m")});
  }
  s.pilot_model = b.Discrete("pilot.model", {"constant", "heading_changes", "careless"}, PilotChoice(x.pilot).Prior());
  const int changes = MaxHeadingChanges(x);
  for (int j = 0; j <= changes; ++j) {
    s.interval.push_back(b.Continuous("pilot.interval[" + std::to_string(j) + "]_s"));
    if (j < changes) s.turn.push_back(b.Continuous("pilot.turn[" + std::to_string(j) + "]_deg"));
  }
  s.n_moving = b.Count("moving_objects", x.moving_objects);
  for (int i = 0; i < static_cast<int>(x.moving_objects.hi); ++i) {
    const std::string at = "moving[" + std::to_string(i) + "].";
    MovingSlots m;
    if (!x.object_classes.empty()) {
      std::vector<json> names;
      for (const ObjectClass& oc : x.object_classes) names.emplace_back(oc.name);
      m.cls = b.Discrete(at + "class", names, ClassChoice(x.object_classes).Prior());
    }
    m.threatening = b.Discrete(at + "threatening", {false, true}, Bernoulli(x.non_threatening_share).Prior());
    m.t_cpa = b.Continuous(at + "time_to_cpa_s");
    m.miss = b.Continuous(at + "miss_distance_m");
    m.miss_clear = b.Continuous(at + "non_threatening_miss_m");
    m.side = b.Discrete(at + "side", {-1, 1}, {0.5, 0.5});
    m.bearing = b.Continuous(at + "approach_bearing_deg");
    m.speed = b.Continuous(at + "speed_mps");
    m.radius = b.Continuous(at + "radius_m");
    m.maneuvering = b.Discrete(at + "maneuvering", {true, false}, Bernoulli(x.maneuvering_share).Prior());
    m.turn_rate = b.Continuous(at + "turn_rate_deg_s");
    m.acceleration = b.Continuous(at + "acceleration_mps2");
    s.moving.push_back(m);
  }
  s.noise = b.Continuous("lidar_noise_scale");
  for (std::size_t i = 0; i < b.layout.components.size(); ++i) {
    (b.layout.components[i].type == Type::kContinuous ? b.layout.continuous : b.layout.discrete).push_back(static_cast<int>(i));
  }
  if (layout) *layout = std::move(b.layout);
  return s;
}


// Draws x from the model for encounter k: the used components from the geometry and pilot
// streams in the order the sampler has always drawn them, the unused slots from their own.
class StreamSource final : public Source {
 public:
  StreamSource(std::uint64_t seed, std::uint64_t k)
      : geo_(seed, k, engine::Stream::kGeometry), pilot_(seed, k, engine::Stream::kPilot), spare_(seed, k, engine::Stream::kModelSpare) {}
  double Continuous(int, const Dist& d, std::uint64_t stream) override { return d.Quantile(Of(stream).Uniform()); }
  int Count(int, const CountDist& d, std::uint64_t stream) override {
    const double u = Of(stream).Uniform();
    if (d.weights.empty()) {
      const double n = std::min(std::floor(d.lo + (d.hi - d.lo + 1.0) * u), d.hi);
      return static_cast<int>(n - d.lo);
    }
    double total = 0.0;
    std::vector<double> cumulative;
    for (std::size_t i = 0; i + 1 < d.weights.size(); ++i) cumulative.push_back(total += d.weights[i]);
    return Pick(cumulative, total + d.weights.back(), u);
  }
  int Choice(int, const std::vector<double>& cumulative, double total, std::uint64_t stream) override {
    return Pick(cumulative, total, Of(stream).Uniform());
  }

 private:
  // The number of thresholds at or below u·total: the draw the sampler has always made.
  static int Pick(const std::vector<double>& cumulative, double total, double u) {
    const double pick = u * total;
    int category = 0;
    while (category < static_cast<int>(cumulative.size()) && pick >= cumulative[static_cast<std::size_t>(category)]) ++category;
    return category;
  }
  engine::UniformSequence& Of(std::uint64_t stream) { return stream == kGeo ? geo_ : stream == kPil ? pilot_ : spare_; }
  engine::UniformSequence geo_, pilot_, spare_;
};

// Given physical values (x as saa sample prints it).
class ValueSource final : public Source {
 public:
  ValueSource(const Layout& layout, const std::vector<double>& values, std::string file)
      : layout_(layout), values_(values), file_(std::move(file)) {}
  double Continuous(int i, const Dist& d, std::uint64_t) override {
    const double v = values_[static_cast<std::size_t>(i)];
    if (d.LogPdf(v) == -std::numeric_limits<double>::infinity()) {
      FailAt(file_, "/x/" + Name(i), v,
             d.fixed() ? "must be " + Num(d.lo) + " (a fixed value of this model)"
                       : "must lie within its distribution's support [" + Num(d.lo) + ", " + Num(d.hi) + "]");
    }
    return v;
  }
  int Count(int i, const CountDist&, std::uint64_t) override { return Category(i); }
  int Choice(int i, const std::vector<double>&, double, std::uint64_t) override { return Category(i); }

 private:
  std::string Name(int i) const { return layout_.components[static_cast<std::size_t>(i)].name; }
  int Category(int i) const {
    const double v = values_[static_cast<std::size_t>(i)];
    const std::vector<double>& prior = layout_.components[static_cast<std::size_t>(i)].prior;
    if (!(v >= 0.0 && v < static_cast<double>(prior.size()) && v == std::floor(v)) || prior[static_cast<std::size_t>(v)] <= 0.0) {
      FailAt(file_, "/x/" + Name(i), v, "must be a category this model gives a non-zero probability");
    }
    return static_cast<int>(v);
  }
  const Layout& layout_;
  const std::vector<double>& values_;
  std::string file_;
};

// A point in standard coordinates: u = Φ(z) through each component's quantile.
class StandardSource final : public Source {
 public:
  StandardSource(const Layout& layout, const StandardPoint& s) : s_(s), position_(layout.components.size(), 0) {
    for (std::size_t j = 0; j < layout.continuous.size(); ++j) position_[static_cast<std::size_t>(layout.continuous[j])] = static_cast<int>(j);
    for (std::size_t j = 0; j < layout.discrete.size(); ++j) position_[static_cast<std::size_t>(layout.discrete[j])] = static_cast<int>(j);
  }
  double Continuous(int i, const Dist& d, std::uint64_t) override {
    if (d.fixed()) return d.lo;
    return d.Quantile(NormalCdf(s_.z.at(static_cast<std::size_t>(position_[static_cast<std::size_t>(i)]))));
  }
  int Count(int i, const CountDist&, std::uint64_t) override { return Category(i); }
  int Choice(int i, const std::vector<double>&, double, std::uint64_t) override { return Category(i); }

 private:
  int Category(int i) const { return s_.d.at(static_cast<std::size_t>(position_[static_cast<std::size_t>(i)])); }
  const StandardPoint& s_;
  std::vector<int> position_;
};

// Records what a walk of the encounter takes from the source: x, which components were used,
// and log p(x) over those. When filling, used components keep their values and the rest are
// drawn (from the spare stream, for a stream source).
class Walker {
 public:
  Walker(const Layout& layout, Source& source) : layout_(layout), source_(source) {
    x.values.assign(layout.components.size(), 0.0);
    x.active.assign(layout.components.size(), 0);
    x.z.assign(layout.components.size(), std::numeric_limits<double>::quiet_NaN());
  }
  double Continuous(int i, const Dist& d, std::uint64_t stream) {
    if (filling && x.active[Index(i)]) return x.values[Index(i)];
    const double v = source_.Continuous(i, d, filling ? kSpare : stream);
    Set(i, v, d.fixed() ? 0.0 : d.LogPdf(v));
    if (standard && !d.fixed()) x.z[Index(i)] = NormalQuantile(std::clamp(d.Cdf(v), 1e-300, 1.0 - 1e-16));
    return v;
  }
  int Count(int i, const CountDist& d, std::uint64_t stream) {
    if (filling && x.active[Index(i)]) return static_cast<int>(x.values[Index(i)]);
    const int v = source_.Count(i, d, filling ? kSpare : stream);
    Set(i, v, std::log(layout_.components[Index(i)].prior.at(static_cast<std::size_t>(v))));
    return v;
  }
  int Choose(int i, const Choice& c, std::uint64_t stream) {
    if (filling && x.active[Index(i)]) return static_cast<int>(x.values[Index(i)]);
    const int v = source_.Choice(i, c.cumulative, c.total, filling ? kSpare : stream);
    Set(i, v, std::log(layout_.components[Index(i)].prior.at(static_cast<std::size_t>(v))));
    return v;
  }
  bool filling = false;
  bool standard = true;  // fill x.z (a flight alone does not need it)
  ParameterVector x;

 private:
  static std::size_t Index(int i) { return static_cast<std::size_t>(i); }
  void Set(int i, double v, double log_density) {
    x.values[Index(i)] = v;
    if (!filling) x.active[Index(i)] = 1, x.log_p += log_density;
  }
  const Layout& layout_;
  Source& source_;
};

Eigen::Vector2d Heading(double rad) { return {std::cos(rad), std::sin(rad)}; }

// Builds encounter k from what `w` gives. With `all`, every component is visited (every slot,
// both branches of every choice): the fill pass that completes x.
// A scenario family: the base scenario with the varied objects' velocities drawn.
engine::Config WalkFamily(const CampaignConfig& c, std::uint64_t k, const Slots& sl, Walker& w) {
  engine::Config e = c.base;
  e.sim.seed = c.seed;
  e.sim.encounter = k;
  for (std::size_t i = 0; i < c.distribution.family.size(); ++i) {
    const ObjectVariation& v = c.distribution.family[i];
    const double speed = w.Continuous(sl.family[i][0], v.speed_mps, kGeo);
    const double heading = engine::DegToRad(w.Continuous(sl.family[i][1], v.heading_deg, kGeo));
    e.scenario.objects[static_cast<std::size_t>(v.object)].velocity_mps = speed * Heading(heading);
  }
  return e;
}

engine::Config Walk(const CampaignConfig& c, std::uint64_t k, const Slots& sl, Walker& w, bool all,
                    std::vector<IntendedCpa>* intended) {
  if (!c.distribution.family.empty()) return WalkFamily(c, k, sl, w);
  const EncounterDistribution& x = c.distribution;
  engine::Config e = c.base;
  e.sim.seed = c.seed;
  e.sim.encounter = k;
  e.scenario.duration_s = x.duration_s;
  e.scenario.objects.clear();

  const double speed = w.Continuous(sl.uav_speed, x.uav_speed_mps, kGeo);
  // Static obstacles ahead along the intended path (north), clear of the start.
  const int n_static = static_cast<int>(x.static_obstacles.lo) + w.Count(sl.n_static, x.static_obstacles, kGeo);
  for (int i = 0; i < (all ? static_cast<int>(sl.statics.size()) : n_static); ++i) {
    const std::array<int, 3>& s = sl.statics[static_cast<std::size_t>(i)];
    const double radius = w.Continuous(s[0], x.static_radius_m, kGeo);
    const double along = w.Continuous(s[1], {x.clear_start_m + radius, x.static_corridor_length_m}, kGeo);
    const double lateral = w.Continuous(s[2], {-x.static_corridor_half_width_m, x.static_corridor_half_width_m}, kGeo);
    if (i < n_static) e.scenario.objects.push_back({{along, lateral}, {0.0, 0.0}, radius, 0.0, 0.0, "static"});
  }

  // The pilot.
  const int model = w.Choose(sl.pilot_model, PilotChoice(x.pilot), kPil);
  double course = 0.0;
  engine::PilotConfig& p = e.scenario.pilot;
  p.label = model == 0 ? "constant" : model == 1 ? "heading_changes" : "careless";
  if (model == 2 && n_static > 0) {
    // Careless: straight at the first static obstacle.
    const Eigen::Vector2d target = e.scenario.objects.front().position_m;
    course = std::atan2(target.y(), target.x());
    p.model = engine::PilotModel::kConstant;
    p.velocity_mps = speed * Heading(course);
  } else if (model != 1) {
    p.model = engine::PilotModel::kConstant;
    p.velocity_mps = speed * Heading(0.0);
  }
  if (model == 1 || all) {
    if (model == 1) p.model = engine::PilotModel::kSchedule, p.steps = {{0.0, speed * Heading(0.0)}};
    double t = w.Continuous(sl.interval[0], x.heading_change_interval_s, kPil), heading = 0.0;
    for (std::size_t j = 0; j < sl.turn.size() && (t < x.duration_s || all); ++j) {
      heading += engine::DegToRad(w.Continuous(sl.turn[j], x.heading_change_deg, kPil));
      if (model == 1 && t < x.duration_s) p.steps.push_back({t, speed * Heading(heading)});
      t += w.Continuous(sl.interval[j + 1], x.heading_change_interval_s, kPil);
    }
  }
  const Eigen::Vector2d v_cmd = speed * Heading(course);
  e.scenario.uav.position_m = Eigen::Vector2d::Zero();
  e.scenario.uav.velocity_mps = v_cmd;
  e.scenario.uav.yaw_deg = engine::RadToDeg(course);

  // Moving objects from their CPA with the intended straight path p(t) = v_cmd t.
  const int n_moving = static_cast<int>(x.moving_objects.lo) + w.Count(sl.n_moving, x.moving_objects, kGeo);
  for (int i = 0; i < (all ? static_cast<int>(sl.moving.size()) : n_moving); ++i) {
    const MovingSlots& m = sl.moving[static_cast<std::size_t>(i)];
    const ObjectClass* cls = nullptr;
    if (m.cls >= 0) cls = &x.object_classes[static_cast<std::size_t>(w.Choose(m.cls, ClassChoice(x.object_classes), kGeo))];
    const bool threatening = w.Choose(m.threatening, Bernoulli(x.non_threatening_share), kGeo) == 1;
    const double t_cpa = w.Continuous(m.t_cpa, x.time_to_cpa_s, kGeo);
    double miss = 0.0;
    if (threatening || all) miss = w.Continuous(m.miss, x.miss_distance_m, kGeo);
    if (!threatening || all) {
      const double clear = w.Continuous(m.miss_clear, x.non_threatening_miss_m, kGeo);
      if (!threatening) miss = clear;
    }
    const double side = w.Choose(m.side, Bernoulli(0.5), kGeo) == 0 ? -1.0 : 1.0;
    const double bearing = engine::DegToRad(w.Continuous(m.bearing, x.approach_bearing_deg, kGeo));
    const double object_speed = w.Continuous(m.speed, cls ? cls->speed_mps : x.object_speed_mps, kGeo);
    const double radius = w.Continuous(m.radius, cls ? cls->radius_m : x.radius_m, kGeo);
    const Eigen::Vector2d v_obj = object_speed * Heading(course + bearing + kPi);  // coming from `bearing`
    Eigen::Vector2d v_rel = v_obj - v_cmd;
    if (v_rel.norm() < 1e-6) v_rel = Heading(course + bearing + kPi) * 1e-6;
    const Eigen::Vector2d n = Eigen::Vector2d(-v_rel.y(), v_rel.x()).normalized();
    // At t_cpa the relative position is perpendicular to v_rel with length `miss`.
    const Eigen::Vector2d p_obj0 = v_cmd * t_cpa + side * miss * n - v_obj * t_cpa;
    engine::ObjectConfig object{p_obj0, v_obj, radius, 0.0, 0.0, cls ? cls->name : "moving"};
    const bool maneuvering = w.Choose(m.maneuvering, Bernoulli(x.maneuvering_share), kGeo) == 0;
    if (maneuvering || all) {
      const double turn = w.Continuous(m.turn_rate, x.turn_rate_deg_s, kGeo);
      const double acceleration = w.Continuous(m.acceleration, x.acceleration_mps2, kGeo);
      if (maneuvering) object.turn_rate_deg_s = turn, object.acceleration_mps2 = acceleration;
    }
    if (i >= n_moving) continue;
    e.scenario.objects.push_back(object);
    if (intended) intended->push_back({t_cpa, miss});
  }

  const double noise = w.Continuous(sl.noise, x.lidar_noise_scale, kGeo);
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

// A model's layout and where each component sits in it, made once per encounter built.
struct Model {
  explicit Model(const EncounterDistribution& d) : slots(MakeSlots(d, &layout)) {}
  Layout layout;
  Slots slots;
};

Encounter Build(const CampaignConfig& c, std::uint64_t k, const Model& m, Source& source, std::vector<IntendedCpa>* intended,
                bool standard = true) {
  Walker w(m.layout, source);
  w.standard = standard;
  Encounter out;
  out.config = Walk(c, k, m.slots, w, false, intended);
  w.filling = true;
  (void)Walk(c, k, m.slots, w, true, nullptr);
  out.x = std::move(w.x);
  return out;
}

Encounter Draw(const CampaignConfig& c, std::uint64_t k, std::vector<IntendedCpa>* intended, bool standard = true) {
  const Model m(c.distribution);
  if (!c.x.empty()) {
    ValueSource source(m.layout, c.x, "x");
    return Build(c, k, m, source, intended, standard);
  }
  StreamSource source(c.seed, k);
  return Build(c, k, m, source, intended, standard);
}

}  // namespace

int MaxHeadingChanges(const EncounterDistribution& x) {
  // A turn j happens at t_j = interval_0 + … + interval_j ≥ (j + 1) lo while t_j < duration;
  // one spare slot covers rounding in that sum.
  const double lo = x.heading_change_interval_s.lo;
  if (!(lo > 0.0)) return kMaxHeadingChanges + 1;
  const double n = std::ceil(x.duration_s / lo);
  return n > kMaxHeadingChanges ? kMaxHeadingChanges + 1 : static_cast<int>(n);
}

Layout ModelLayout(const EncounterDistribution& d) {
  Layout layout;
  MakeSlots(d, &layout);
  return layout;
}

Encounter DrawEncounter(const CampaignConfig& c, std::uint64_t k) { return Draw(c, k, nullptr); }

Encounter EncounterFromValues(const CampaignConfig& c, std::uint64_t k, const std::vector<double>& values,
                              const std::string& file) {
  const Model m(c.distribution);
  if (values.size() != m.layout.components.size()) {
    throw engine::ConfigError(file + ": x has " + std::to_string(values.size()) + " components; this model has " +
                              std::to_string(m.layout.components.size()));
  }
  ValueSource source(m.layout, values, file);
  return Build(c, k, m, source, nullptr);
}

Encounter EncounterAt(const CampaignConfig& c, std::uint64_t k, const StandardPoint& s) {
  const Model m(c.distribution);
  StandardSource source(m.layout, s);
  return Build(c, k, m, source, nullptr);
}

engine::Config SampleEncounter(const CampaignConfig& c, std::uint64_t k) { return Draw(c, k, nullptr, false).config; }

std::vector<IntendedCpa> IntendedGeometry(const CampaignConfig& c, std::uint64_t k) {
  std::vector<IntendedCpa> out;
  Draw(c, k, &out);
  return out;
}

}  // namespace saa::sampler
