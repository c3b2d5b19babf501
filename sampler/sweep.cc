#include "sampler/sweep.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>

#include "engine/config.h"
#include "engine/json_input.h"
#include "engine/rng.h"
#include "engine/settings.h"

namespace saa::sampler {

using json = nlohmann::json;
using ordered_json = nlohmann::ordered_json;
using engine::settings::Between;
using engine::settings::FailAt;
using engine::settings::SettingsReader;

namespace {

// What a sweep may not change: the encounters themselves and who flies them. A point that
// changed them would no longer fly the same encounters as its neighbours.
constexpr const char* kFixed[] = {"/campaign/encounters", "/campaign/first",      "/campaign/seed",
                                  "/campaign/avoiders",   "/campaign/block_size", "/campaign/inject_divergence",
                                  "/campaign/x",          "/avoider/name",        "/description"};

bool Within(const std::string& pointer, const std::string& prefix) {
  return pointer == prefix ||
         (pointer.size() > prefix.size() && pointer.compare(0, prefix.size(), prefix) == 0 && pointer[prefix.size()] == '/');
}

// Every pointer of a JSON document that names a value (objects are walked into; an array is
// a value, and so are its elements).
void Pointers(const ordered_json& j, const std::string& at, std::vector<std::string>& out) {
  if (!at.empty()) out.push_back(at);
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) Pointers(value, engine::AppendPointerToken(at, key), out);
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) Pointers(j[i], at + "/" + std::to_string(i), out);
  }
}

std::string LastToken(const std::string& pointer) {
  const std::size_t slash = pointer.rfind('/');
  return slash == std::string::npos ? pointer : pointer.substr(slash + 1);
}

// `count` values from `from` to `to`, evenly spaced (in log when `log`), the ends exact.
std::vector<double> Spaced(double from, double to, std::uint64_t count, bool log) {
  std::vector<double> v;
  for (std::uint64_t i = 0; i < count; ++i) {
    const double f = count == 1 ? 0.0 : static_cast<double>(i) / static_cast<double>(count - 1);
    v.push_back(i == 0           ? from
                : i + 1 == count ? to
                : log            ? std::exp(std::log(from) + f * (std::log(to) - std::log(from)))
                                 : from + f * (to - from));
  }
  return v;
}

json ValueOf(const SweepAxis& a, double v) { return a.integer ? json(static_cast<std::int64_t>(std::llround(v))) : json(v); }

SweepAxis ReadAxis(const json& j, const std::string& file, const std::string& at, const ordered_json& base,
                   const std::vector<std::string>& known) {
  SettingsReader r(j, file, at);
  SweepAxis a;
  r.Document("pointer", "string", "", "where the axis points: a JSON pointer into the campaign config (saa defaults)");
  const json* p = r.Find("pointer");
  if (!p || !p->is_string() || p->get<std::string>().empty() || p->get<std::string>()[0] != '/') {
    FailAt(file, at + "/pointer", p ? *p : json(json::value_t::discarded), "must be a JSON pointer such as \"/zones/gamma2_m\"");
  }
  a.pointer = p->get<std::string>();
  if (std::find(known.begin(), known.end(), a.pointer) == known.end()) {
    // The nearest known pointer; one that ends in the same key wins (a key in another section).
    std::string nearest;
    std::size_t best = std::numeric_limits<std::size_t>::max();
    for (const std::string& k : known) {
      const std::size_t d = LastToken(k) == LastToken(a.pointer) ? 0 : engine::EditDistance(k, a.pointer);
      if (d < best) best = d, nearest = k;
    }
    FailAt(file, at + "/pointer", *p,
           "names no key of the campaign config (saa defaults lists them)" +
               (best <= std::max<std::size_t>(3, a.pointer.size() / 4) ? "; did you mean \"" + nearest + "\"?" : ""));
  }
  for (const char* fixed : kFixed) {
    if (Within(a.pointer, fixed)) {
      FailAt(file, at + "/pointer", *p,
             "must not be swept: every point flies the same encounters with the same avoiders (set it in the sweep "
             "section or the base campaign)");
    }
  }
  const json& current = base.at(json::json_pointer(a.pointer));
  if (current.is_object()) {
    FailAt(file, at + "/pointer", *p, "names a section; an axis sets one key (or one element of a list)");
  }
  r.Document("name", "string", "", "how reports and pages label the axis (default: the pointer's last token)");
  a.name = LastToken(a.pointer);
  r.String("name", a.name, 64, "");
  if (a.name.empty()) r.Fail("name", a.name, "must not be empty");
  r.Document("values", "array", json::array(), "the values the axis takes, in order (or give from, to and count)",
             engine::settings::Any(), "value");
  const json* values = r.Find("values");
  r.Document("from", "number", nullptr, "a range's first value");
  r.Document("to", "number", nullptr, "a range's last value");
  double from = std::numeric_limits<double>::quiet_NaN(), to = from;
  int count = 0;
  std::string scale = "linear";
  r.Number("from", from, engine::settings::Any(), "");
  r.Number("to", to, engine::settings::Any(), "");
  r.Integer("count", count, Between(1, static_cast<double>(kMaxSweepPoints)), "a range's number of values (grid)");
  r.Document("scale", "enum", scale, "a range's spacing", engine::settings::Any(), {}, {"linear", "log"});
  r.String("scale", scale, 16, "");
  r.Bool("integer", a.integer, "a range of whole numbers: each value is rounded to the nearest");
  r.Finish();
  const bool range = r.Find("from") || r.Find("to") || r.Find("count");
  if (values && range) r.Fail("values", *values, "give either values or a range (from, to, count), not both");
  if (values) {
    if (!values->is_array() || values->empty()) r.Fail("values", *values, "must be a non-empty array of values");
    if (values->size() > kMaxSweepPoints) r.Fail("values", *values, "must hold at most " + std::to_string(kMaxSweepPoints));
    for (const json& v : *values) a.values.push_back(v);
    if (a.integer) r.Fail("integer", a.integer, "applies to a range; write a list's values as whole numbers");
    return a;
  }
  if (!range) FailAt(file, at, j, "needs values, or a range: from, to and count");
  if (!r.Find("from") || !r.Find("to")) r.Fail(r.Find("from") ? "to" : "from", j, "a range needs from, to and count");
  if (!r.Find("count")) r.Fail("count", j, "a range needs from, to and count");
  if (scale != "linear" && scale != "log") r.Fail("scale", scale, "must be linear or log");
  a.range = true, a.from = from, a.to = to, a.log = scale == "log";
  if (!(from != to) && count > 1) r.Fail("to", to, "must differ from from when count > 1");
  if (a.log && !(from > 0.0 && to > 0.0)) r.Fail(from > 0.0 ? "to" : "from", from > 0.0 ? to : from, "a log range must be > 0");
  for (const double v : Spaced(from, to, static_cast<std::uint64_t>(count), a.log)) a.values.push_back(ValueOf(a, v));
  return a;
}

// The grid's points: the last axis varies fastest.
void GridPoints(SweepConfig& s) {
  std::uint64_t n = 1;
  for (const SweepAxis& a : s.axes) {
    n *= a.values.size();
    if (n > kMaxSweepPoints) {
      FailAt(s.file, "/sweep/axes", json(json::value_t::discarded),
             "the grid has more than " + std::to_string(kMaxSweepPoints) + " points; use fewer values or a latin_hypercube");
    }
  }
  for (std::uint64_t i = 0; i < n; ++i) {
    SweepPoint p;
    std::uint64_t rest = i;
    p.grid.assign(s.axes.size(), 0);
    for (std::size_t a = s.axes.size(); a-- > 0;) {
      p.grid[a] = rest % s.axes[a].values.size();
      rest /= s.axes[a].values.size();
    }
    for (std::size_t a = 0; a < s.axes.size(); ++a) p.values.push_back(s.axes[a].values[p.grid[a]]);
    s.points.push_back(std::move(p));
  }
}

// A Latin hypercube of n points: each axis's n strata are each used once, in an order and at
// a place within the stratum drawn from (design seed, axis). A range axis takes any value of
// its range (evenly in log for a log range); a list axis takes the value its stratum falls on.
void LatinHypercube(SweepConfig& s) {
  const std::uint64_t n = s.design_points;
  s.points.assign(n, SweepPoint{});
  for (std::size_t a = 0; a < s.axes.size(); ++a) {
    const SweepAxis& axis = s.axes[a];
    engine::UniformSequence u(s.design_seed, a, engine::Stream::kDesign);
    std::vector<std::uint64_t> order(n);
    std::iota(order.begin(), order.end(), 0);
    for (std::uint64_t i = n; i > 1; --i) {  // Fisher–Yates
      const auto j = static_cast<std::uint64_t>(u.Uniform() * static_cast<double>(i));
      std::swap(order[i - 1], order[std::min(j, i - 1)]);
    }
    for (std::uint64_t i = 0; i < n; ++i) {
      const double f = (static_cast<double>(order[i]) + u.Uniform()) / static_cast<double>(n);  // in (0, 1)
      if (axis.range) {
        const double v = axis.log ? std::exp(std::log(axis.from) + f * (std::log(axis.to) - std::log(axis.from)))
                                  : axis.from + f * (axis.to - axis.from);
        s.points[i].values.push_back(ValueOf(axis, v));
      } else {
        const auto k =
            std::min<std::size_t>(axis.values.size() - 1, static_cast<std::size_t>(f * static_cast<double>(axis.values.size())));
        s.points[i].values.push_back(axis.values[k]);
      }
    }
  }
}

// Builds and validates point i's campaign: the base with each axis's value set.
void BuildPoint(SweepConfig& s, std::size_t i, const ordered_json& base, const PointResolver& resolve) {
  SweepPoint& p = s.points[i];
  ordered_json j = base;
  for (std::size_t a = 0; a < s.axes.size(); ++a) j[ordered_json::json_pointer(s.axes[a].pointer)] = p.values[a];
  try {
    const std::string source = s.file + " point " + std::to_string(i);
    p.campaign = CampaignFromJson(json(j), source);
    if (resolve) resolve(p.campaign, source);
  } catch (const engine::ConfigError& e) {
    // Name the axis whose key broke the rule, else every axis's value (a rule across keys).
    std::string axis_at = "/sweep/axes", set;
    for (std::size_t a = 0; a < s.axes.size(); ++a) {
      set += (set.empty() ? "" : ", ") + s.axes[a].pointer + " = " + p.values[a].dump();
      if (!e.pointer.empty() && Within(e.pointer, s.axes[a].pointer)) axis_at = "/sweep/axes/" + std::to_string(a);
    }
    const std::string why = e.rule.empty() ? e.what() : e.pointer + ": " + e.rule;
    FailAt(s.file, axis_at, json(json::value_t::discarded), "point " + std::to_string(i) + " (" + set + "): " + why);
  }
}

}  // namespace

const std::vector<std::string>& SweepMetricNames() {
  static const std::vector<std::string> kNames = {
      "collision_rate", "risk_ratio",      "near_miss_rate",  "intervention_rate", "unnecessary_intervention_rate",
      "avoid_episodes", "time_in_avoid_s", "time_in_coast_s", "path_deviation_m",  "velocity_overshoot_mps",
      "min_rd_p05_m"};
  return kNames;
}

SweepConfig SweepFromJson(const json& j, const std::string& file, const PointResolver& resolve,
                          const ordered_json& avoider_defaults) {
  if (!j.is_object()) FailAt(file, "", j, "must be an object");
  SweepConfig s;
  s.file = file;
  SettingsReader top(j, file, "");
  top.String("description", s.description, 4096, "what the sweep studies");
  SettingsReader r =
      top.Child("sweep", "a sweep file: a base campaign, avoiders and axes; each point a campaign (docs/sweeps.md)");
  top.Finish();
  if (!top.Find("sweep")) FailAt(file, "/sweep", json(json::value_t::discarded), "missing: a sweep file has a \"sweep\" section");
  r.String("campaign", s.campaign_file, 4096,
           "the base campaign file, relative to the sweep file (default: the built-in default campaign)");
  if (s.campaign_file.empty()) {
    s.base = DefaultCampaign();
  } else {
    std::filesystem::path path = s.campaign_file;
    if (path.is_relative()) path = std::filesystem::path(file).parent_path() / path;
    s.campaign_file = path.lexically_normal().string();
    s.base = LoadCampaign(s.campaign_file);
  }
  r.Document("avoiders", "array", json::array(), "the avoiders every point flies; none (the pilot alone) flies too, first",
             engine::settings::Any(), "string");
  if (const json* a = r.Find("avoiders")) {
    if (!a->is_array() || a->empty()) r.Fail("avoiders", *a, "must be a non-empty array of avoider names");
    std::vector<std::string> names = {"none"};
    for (const json& name : *a) {
      if (!name.is_string()) r.Fail("avoiders", *a, "must be a non-empty array of avoider names");
      if (std::find(names.begin() + 1, names.end(), name.get<std::string>()) != names.end())
        r.Fail("avoiders", *a, "must not name an avoider twice");
      if (name.get<std::string>() != "none") names.push_back(name.get<std::string>());
    }
    s.base.avoiders = names;
  } else if (std::find(s.base.avoiders.begin(), s.base.avoiders.end(), "none") == s.base.avoiders.end()) {
    s.base.avoiders.insert(s.base.avoiders.begin(), "none");
  }
  std::uint64_t encounters = 0;
  r.Unsigned("encounters", encounters, "encounters per point (default: the base campaign's)",
             Between(0, static_cast<double>(kMaxEncounters)));
  if (encounters > 0) s.base.encounters = encounters;
  std::string design = "grid";
  r.Document("design", "enum", design, "grid (every combination of the axes' values) or latin_hypercube", engine::settings::Any(),
             {}, {"grid", "latin_hypercube"});
  r.String("design", design, 32, "");
  if (design != "grid" && design != "latin_hypercube") r.Fail("design", design, "must be grid or latin_hypercube");
  s.design = design == "grid" ? SweepDesign::kGrid : SweepDesign::kLatinHypercube;
  r.Unsigned("points", s.design_points, "latin_hypercube: the number of points",
             Between(0, static_cast<double>(kMaxSweepPoints)));
  r.Unsigned("design_seed", s.design_seed, "latin_hypercube: the seed of its draws");
  if (s.design == SweepDesign::kLatinHypercube && s.design_points < 2) {
    r.Fail("points", s.design_points, "a latin_hypercube needs points >= 2");
  }
  if (s.design == SweepDesign::kGrid && r.Find("points")) r.Fail("points", s.design_points, "applies to a latin_hypercube only");
  {
    SettingsReader pr = r.Child("pareto", "the pair of point metrics whose Pareto front the report lists, both minimised");
    pr.Document("x", "enum", s.pareto_x, "the front's x metric", engine::settings::Any(), {}, SweepMetricNames());
    pr.Document("y", "enum", s.pareto_y, "the front's y metric", engine::settings::Any(), {}, SweepMetricNames());
    pr.String("x", s.pareto_x, 64, "");
    pr.String("y", s.pareto_y, 64, "");
    pr.Finish();
    const std::vector<std::string>& names = SweepMetricNames();
    std::string valid;
    for (const std::string& n : names) valid += (valid.empty() ? "" : ", ") + n;
    for (const auto& [key, value] : {std::pair{"x", &s.pareto_x}, std::pair{"y", &s.pareto_y}}) {
      if (std::find(names.begin(), names.end(), *value) == names.end())
        FailAt(file, std::string("/sweep/pareto/") + key, *value, "must be one of " + valid);
    }
    if (s.pareto_x == s.pareto_y) FailAt(file, "/sweep/pareto/y", s.pareto_y, "must differ from x");
  }
  r.Document("axes", "array", json::array(), "the axes: each a pointer into the campaign config and its values",
             engine::settings::Any(), "object");
  const json* axes = r.Find("axes");
  r.Finish();
  if (!axes || !axes->is_array() || axes->empty()) {
    FailAt(file, "/sweep/axes", axes ? *axes : json(json::value_t::discarded), "must be a non-empty array of axes");
  }
  const ordered_json base = CampaignToJson(s.base);
  // What an axis may point at: the base campaign's keys, and every avoider's settings.
  ordered_json keys = base;
  for (const auto& [name, section] : avoider_defaults.items()) {
    ordered_json& mine = keys["avoider"][name];
    for (const auto& [key, value] : section.items()) {
      if (!mine.contains(key)) mine[key] = value;
    }
  }
  std::vector<std::string> known;
  Pointers(keys, "", known);
  for (std::size_t i = 0; i < axes->size(); ++i) {
    const std::string at = "/sweep/axes/" + std::to_string(i);
    if (!(*axes)[i].is_object())
      FailAt(file, at, (*axes)[i], "must be an object: {pointer, values} or {pointer, from, to, count}");
    SweepAxis a = ReadAxis((*axes)[i], file, at, keys, known);
    for (const SweepAxis& other : s.axes) {
      if (Within(a.pointer, other.pointer) || Within(other.pointer, a.pointer))
        FailAt(file, at + "/pointer", a.pointer, "overlaps the axis " + other.pointer);
      if (other.name == a.name) FailAt(file, at + "/name", a.name, "must differ from every other axis's name");
    }
    if (s.design == SweepDesign::kLatinHypercube && !a.range && a.values.size() < 2) {
      FailAt(file, at + "/values", (*axes)[i]["values"], "a latin_hypercube axis needs two or more values, or a range");
    }
    s.axes.push_back(std::move(a));
  }
  if (s.design == SweepDesign::kGrid) {
    GridPoints(s);
  } else {
    LatinHypercube(s);
  }
  for (std::size_t i = 0; i < s.points.size(); ++i) BuildPoint(s, i, base, resolve);
  return s;
}

ordered_json SweepToJson(const SweepConfig& s) {
  ordered_json axes = ordered_json::array();
  for (const SweepAxis& a : s.axes) {
    ordered_json axis = {{"name", a.name}, {"pointer", a.pointer}, {"values", a.values}};
    if (a.range) {
      axis["range"] = {{"from", a.from}, {"to", a.to}, {"scale", a.log ? "log" : "linear"}, {"integer", a.integer}};
    }
    axes.push_back(axis);
  }
  ordered_json out = {{"file", s.file},
                      {"description", s.description},
                      {"campaign", s.campaign_file.empty() ? ordered_json(nullptr) : ordered_json(s.campaign_file)},
                      {"avoiders", s.base.avoiders},
                      {"encounters", s.base.encounters},
                      {"design", s.design == SweepDesign::kGrid ? "grid" : "latin_hypercube"},
                      {"axes", axes},
                      {"pareto", {{"x", s.pareto_x}, {"y", s.pareto_y}}}};
  if (s.design == SweepDesign::kLatinHypercube) out["points"] = s.design_points, out["design_seed"] = s.design_seed;
  return out;
}

ordered_json PointOverrides(const SweepConfig& s, std::size_t i) {
  ordered_json out = ordered_json::array();
  for (std::size_t a = 0; a < s.axes.size(); ++a) {
    out.push_back({{"axis", s.axes[a].name}, {"pointer", s.axes[a].pointer}, {"value", s.points[i].values[a]}});
  }
  return out;
}

ordered_json PointCampaignJson(const SweepConfig& s, std::size_t i) {
  std::string set;
  for (std::size_t a = 0; a < s.axes.size(); ++a)
    set += (a ? ", " : "") + s.axes[a].pointer + " = " + s.points[i].values[a].dump();
  ordered_json j = {{"description", "point " + std::to_string(i) + " of the sweep " + s.file + ": " + set}};
  const ordered_json campaign = CampaignToJson(s.points[i].campaign);  // outlives the loop
  for (const auto& [key, value] : campaign.items()) j[key] = value;
  return j;
}

}  // namespace saa::sampler
