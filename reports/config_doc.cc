#include "reports/config_doc.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "avoiders/avoider.h"
#include "engine/config.h"
#include "reports/text.h"
#include "sampler/sampler.h"
#include "sampler/sweep.h"

namespace saa::reports {
namespace {

using engine::settings::KeyInfo;
using engine::settings::KeyRecorder;
using engine::settings::Rule;
using nlohmann::json;
using nlohmann::ordered_json;

// What a table cannot say: cross-key rules, sources, closed-loop poles. Keyed by section.
const std::map<std::string, std::string>& SectionNotes() {
  static const std::map<std::string, std::string> kNotes = {
      {"",
       "A config is a JSON object; every key is optional and defaults to the value shown. The defaults together "
       "are the paper's Section VI scenario with the OS4 vehicle (`saa defaults` prints them all). Unknown keys "
       "are errors, with the nearest known key suggested. Units are SI and in the key names; angles are radians "
       "except keys ending in `_deg`. Frames are NED: x north, y east, z down. A campaign file is a config with a "
       "`campaign` section: the rest is the base config of every encounter."},
      {"/vehicle",
       "Bouabdallah & Siegwart, *Backstepping and Sliding-mode Techniques Applied to an Indoor Micro "
       "Quadrotor*, ICRA 2005 (docs/model.md, \"Vehicle\"). Hover speed √(mg/4b) = 225.7 rad/s; the rotor limits must "
       "bracket it."},
      {"/control",
       "Closed-loop poles of the defaults with the OS4: roll and pitch s² + 80 s + 1600 (a double pole "
       "at −40 rad/s); yaw s² + 20 s + 100 (−10 rad/s, soft because the OS4's yaw torque saturates near "
       "0.15 N m); horizontal velocity −5 rad/s outside the acceleration limit; altitude s² + 6 s + 9. "
       "w = (K/2)² I/L places each attitude pair on a double pole: scale w with the inertia if you "
       "change the vehicle. Both loop rates must divide 1/`sim.dt_s` into whole steps."},
      {"/zones",
       "Distances from the UAV's centre to an object's periphery; 0 < γ4 < γ3 < γ2 ≤ γ1. A track is a "
       "threat in Ω or A, or in C with TTC below `ttc_threshold_s`."},
      {"/scenario/objects/*",
       "Each object is a vertical cylinder of infinite height, moving at constant velocity "
       "unless it turns or changes speed; a static obstacle has velocity [0, 0]."},
      {"/perception/lidar", "`rate_hz` must divide 1/`sim.dt_s`; `range_max_m` must exceed `range_min_m`."},
      {"/perception/tracking", "`confirm_hits` must not exceed `confirm_window`."},
      {"/avoider",
       "Each avoider's settings live in a section named after it; `saa validate` checks every section "
       "present, whichever avoider flies."},
      {"/campaign",
       "Encounter k depends only on (seed, k): geometry and pilot draw from separate Philox streams "
       "keyed by (seed, k), LIDAR noise from a third keyed by (seed, k, scan, beam). Every avoider flies "
       "the same encounters with the same noise."},
  };
  return kNotes;
}

std::string Parent(const std::string& pointer) { return pointer.substr(0, pointer.rfind('/')); }
std::string Leaf(const std::string& pointer) { return pointer.substr(pointer.rfind('/') + 1); }

std::string Number(double v) {
  std::ostringstream s;
  s.precision(12);
  s << v;
  return s.str();
}

std::string Allowed(const KeyInfo& k) {
  if (!k.choices.empty()) {
    std::string out;
    for (const std::string& c : k.choices) out += (out.empty() ? "" : ", ") + std::string("`\"") + c + "\"`";
    return out;
  }
  const bool bounded = std::isfinite(k.rule.lo) || std::isfinite(k.rule.hi);
  std::string rule = bounded ? k.rule.Describe().substr(std::string("must be ").size()) : "";
  for (const auto& [from, to] : {std::pair<std::string, std::string>{">=", "≥"}, {"<=", "≤"}}) {
    if (const std::size_t at = rule.find(from); at != std::string::npos) rule.replace(at, from.size(), to);
  }
  if (k.type == "distribution" || k.type == "count_distribution") return "lo ≤ hi" + (bounded ? ", both " + rule : "");
  return rule;
}

std::string TypeName(const KeyInfo& k) {
  if (k.type == "unsigned") return "integer ≥ 0";
  if (k.type == "enum" || k.type == "avoider") return "string";
  if (k.type == "vec2") return "[x, y]";
  if (k.type == "distribution") return "distribution";
  if (k.type == "parameters") return "object {component: value}";
  if (k.type == "provenance") return "object";
  if (k.type == "count_distribution") return "count distribution";
  if (k.type == "number_or_null") return "number or null";
  if (k.type == "array")
    return k.items == "object"   ? "array of objects"
           : k.items == "string" ? "array of strings"
           : k.items == "value"  ? "array of values"
                                 : "array of integers ≥ 0";
  return k.type;
}

std::string DefaultText(const KeyInfo& k) {
  if (k.default_value.is_discarded()) return "";
  if (k.default_value.is_array() && k.items == "object") {
    return k.default_value.empty() ? "[]" : std::to_string(k.default_value.size()) + " (see `saa defaults`)";
  }
  if (k.default_value.is_number_float()) return Number(k.default_value.get<double>());
  if (k.default_value.is_array()) {
    std::string out;
    for (const json& v : k.default_value)
      out += (out.empty() ? "" : ", ") + (v.is_number_float() ? Number(v.get<double>()) : v.dump());
    return "[" + out + "]";
  }
  return k.default_value.dump();
}

ordered_json NumberSchema(const Rule& r, const char* type) {
  ordered_json s = {{"type", type}};
  if (std::isfinite(r.lo)) s[r.lo_open ? "exclusiveMinimum" : "minimum"] = r.lo;
  if (std::isfinite(r.hi)) s[r.hi_open ? "exclusiveMaximum" : "maximum"] = r.hi;
  return s;
}

ordered_json LeafSchema(const KeyInfo& k) {
  ordered_json s;
  if (k.type == "number")
    s = NumberSchema(k.rule, "number");
  else if (k.type == "integer")
    s = NumberSchema(k.rule, "integer");
  else if (k.type == "unsigned") {
    s = NumberSchema(k.rule, "integer");
    if (!s.contains("minimum") && !s.contains("exclusiveMinimum")) s["minimum"] = 0;
  } else if (k.type == "number_or_null") {
    s = NumberSchema(k.rule, "number");
    s["type"] = {"number", "null"};
  } else if (k.type == "boolean")
    s = {{"type", "boolean"}};
  else if (k.type == "string")
    s = {{"type", "string"}};
  else if (k.type == "enum" || k.type == "avoider")
    s = {{"enum", k.choices}};
  else if (k.type == "vec2")
    s = {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2}};
  else if (k.type == "provenance")
    s = {{"type", "object"}};
  else if (k.type == "parameters")
    s = {{"type", "object"}, {"additionalProperties", {{"type", {"number", "string", "boolean"}}}}};
  else if (k.type == "distribution") {
    // [lo, hi] (uniform), {"uniform": [lo, hi]}, or a normal or lognormal truncated to "within".
    const ordered_json pair = {{"type", "array"}, {"items", NumberSchema(k.rule, "number")}, {"minItems", 2}, {"maxItems", 2}};
    const ordered_json params = {{"type", "array"}, {"items", {{"type", "number"}}}, {"minItems", 2}, {"maxItems", 2}};
    s = {{"oneOf",
          {pair,
           {{"type", "object"}, {"additionalProperties", false}, {"required", {"uniform"}}, {"properties", {{"uniform", pair}}}},
           {{"type", "object"},
            {"additionalProperties", false},
            {"required", {"normal", "within"}},
            {"properties", {{"normal", params}, {"within", pair}}}},
           {{"type", "object"},
            {"additionalProperties", false},
            {"required", {"lognormal", "within"}},
            {"properties", {{"lognormal", params}, {"within", pair}}}}}}};
  } else if (k.type == "count_distribution") {
    const ordered_json pair = {{"type", "array"}, {"items", NumberSchema(k.rule, "integer")}, {"minItems", 2}, {"maxItems", 2}};
    s = {{"oneOf",
          {pair,
           {{"type", "object"},
            {"additionalProperties", false},
            {"required", {"from", "weights"}},
            {"properties",
             {{"from", NumberSchema(k.rule, "integer")},
              {"weights", {{"type", "array"}, {"items", {{"type", "number"}, {"minimum", 0}}}, {"minItems", 1}}}}}}}}};
  } else if (k.type == "array") {
    if (k.items == "string" && !k.choices.empty())
      s = {{"type", "array"}, {"items", {{"enum", k.choices}}}};
    else if (k.items == "string")
      s = {{"type", "array"}, {"items", {{"type", "string"}}}};
    else if (k.items == "unsigned")
      s = {{"type", "array"}, {"items", {{"type", "integer"}, {"minimum", 0}}}};
    else if (k.items == "value")
      s = {{"type", "array"}, {"minItems", 1}};
    else
      s = {{"type", "array"}, {"items", {{"type", "object"}}}};
  } else {
    s = {{"type", "object"}, {"additionalProperties", false}, {"properties", ordered_json::object()}};
  }
  if (!k.doc.empty()) s["description"] = k.doc;
  if (!k.default_value.is_discarded()) s["default"] = ordered_json::parse(k.default_value.dump());
  return s;
}

}  // namespace

std::vector<KeyInfo> ConfigKeys() {
  KeyRecorder recorder;
  // The plain config first (the constant pilot), then a campaign whose base visits what only
  // appears inside arrays and the schedule pilot; the recorder keeps each key's first record,
  // and each default is the value a key holds before it is read.
  engine::ConfigFromJson(json::object(), "defaults");
  const json probe = {
      {"campaign", {{"distribution", {{"object_classes", {json::object()}}, {"family", {{{"object", 0}}}}}}}},
      {"scenario", {{"objects", {json::object()}}, {"pilot", {{"model", "schedule"}, {"steps", {{{"t_s", 0}}}}}}}}};
  sampler::CampaignFromJson(probe, "defaults");
  // A sweep file's section: a Latin hypercube visits its every key.
  sampler::SweepFromJson(json{{"sweep",
                               {{"design", "latin_hypercube"},
                                {"points", 2u},
                                {"axes", {{{"pointer", "/zones/gamma2_m"}, {"from", 20.0}, {"to", 21.0}, {"count", 1}}}}}}},
                         "defaults");
  avoiders::DocumentAvoiders();
  std::vector<KeyInfo> keys = recorder.keys();
  // The avoider's name: its choices are the registry.
  for (KeyInfo& k : keys) {
    if (k.type == "avoider") k.choices = avoiders::AvoiderNames();
    if (k.pointer == "/campaign/avoiders") k.choices = avoiders::AvoiderNames();
  }
  return keys;
}

std::string UnitOf(const std::string& key) {
  static const std::pair<const char*, const char*> kSuffixes[] = {
      {"_m2ps3", "m²/s³"}, {"_mps2", "m/s²"}, {"_mps", "m/s"}, {"_radps", "rad/s"}, {"_deg_s", "deg/s"},
      {"_deg", "deg"},     {"_rad", "rad"},   {"_hz", "Hz"},   {"_kgm2", "kg m²"},  {"_kg", "kg"},
      {"_nms2", "N m s²"}, {"_ns2", "N s²"},  {"_us", "µs"},   {"_s", "s"},         {"_m", "m"}};
  for (const auto& [suffix, unit] : kSuffixes) {
    const std::string s = suffix;
    if (key.size() > s.size() && key.compare(key.size() - s.size(), s.size(), s) == 0) return unit;
  }
  return "";
}

std::string ConfigReferenceMarkdown() {
  const std::vector<KeyInfo> keys = ConfigKeys();
  // Sections in the order their object was first read; the top level first.
  std::vector<std::string> sections = {""};
  std::map<std::string, const KeyInfo*> section_info;
  for (const KeyInfo& k : keys) {
    const bool container = k.type == "object" || (k.type == "array" && k.items == "object");
    if (!container) continue;
    const std::string name = k.type == "array" ? k.pointer + "/*" : k.pointer;
    section_info[name] = &k;
  }
  // Order: a section right after its parent's keys were listed, depth first in reading order.
  std::vector<std::string> ordered;
  const auto visit = [&](const auto& self, const std::string& section) -> void {
    ordered.push_back(section);
    for (const KeyInfo& k : keys) {
      if (Parent(k.pointer) != section) continue;
      const std::string child = k.type == "array" && k.items == "object" ? k.pointer + "/*" : k.pointer;
      if (section_info.count(child) && std::find(ordered.begin(), ordered.end(), child) == ordered.end()) self(self, child);
    }
  };
  visit(visit, "");

  std::string out =
      "# Config reference\n\n"
      "Generated from the config readers by `saa defaults --markdown`; a test fails when this page differs from "
      "its output. The same definitions give the JSON Schema, [schemas/config.schema.json](schemas/config.schema.json) "
      "(`saa defaults --schema`).\n\n"
      "A **distribution** is `[lo, hi]` (uniform; lo = hi is a fixed value), `{\"uniform\": [lo, hi]}`, "
      "`{\"normal\": [mean, sd], \"within\": [lo, hi]}` or `{\"lognormal\": [median, sigma], \"within\": [lo, hi]}` "
      "(truncated to `within`; sigma is that of the logarithm). A **count distribution** is `[lo, hi]` (whole numbers, "
      "uniform) or `{\"from\": lo, \"weights\": [w_lo, w_lo+1, …]}`. Each draw is a component of the encounter's "
      "parameter vector x: see [estimate.md](estimate.md).\n\n";
  for (const std::string& section : ordered) {
    std::string rows;
    for (const KeyInfo& k : keys) {
      if (Parent(k.pointer) != section || section_info.count(k.pointer)) continue;
      rows += "| `" + Leaf(k.pointer) + "` | " + TypeName(k) + " | " + MarkdownCell(DefaultText(k)) + " | " + UnitOf(Leaf(k.pointer)) +
              " | " + MarkdownCell(Allowed(k)) + " | " + MarkdownCell(k.doc) + " |\n";
    }
    std::string title = section.empty() ? "top level" : section.substr(1);
    std::replace(title.begin(), title.end(), '/', '.');
    const auto info = section_info.find(section);
    out += "## `" + title + "`" + (info != section_info.end() && !info->second->doc.empty() ? ": " + info->second->doc : "") +
           "\n\n";
    if (const auto note = SectionNotes().find(section); note != SectionNotes().end()) out += note->second + "\n\n";
    if (!rows.empty()) out += "| key | type | default | unit | allowed | meaning |\n|---|---|---|---|---|---|\n" + rows + "\n";
    // Sub-sections read as objects are named in the parent's table too.
    std::string subs;
    for (const std::string& name : ordered) {
      if (!name.empty() && Parent(name) == section && name.back() != '*')
        subs += (subs.empty() ? "" : ", ") + std::string("`") + Leaf(name) + "`";
    }
    if (!subs.empty()) out += "Sections: " + subs + ".\n\n";
  }
  return out;
}

ordered_json ConfigSchema() {
  const std::vector<KeyInfo> keys = ConfigKeys();
  ordered_json root = {{"$schema", "https://json-schema.org/draft/2020-12/schema"},
                       {"$id", "urn:saa:schema:config"},
                       {"title", "saa config, campaign or sweep file"},
                       {"description",
                        "Generated by saa defaults --schema from the config readers. Cross-key rules "
                        "(zone order, loop rates dividing the step, ...) are checked by saa validate."},
                       {"type", "object"},
                       {"additionalProperties", false},
                       {"properties", ordered_json::object()}};
  // The schema node of a pointer: an object's properties, or an array's items for "*".
  const auto node = [&](const std::string& pointer) -> ordered_json& {
    ordered_json* at = &root;
    std::size_t i = 0;
    while (i < pointer.size()) {
      const std::size_t next = pointer.find('/', i + 1);
      const std::string part = pointer.substr(i + 1, next == std::string::npos ? std::string::npos : next - i - 1);
      if (part == "*") {
        ordered_json& items = (*at)["items"];
        if (!items.contains("properties"))
          items = {{"type", "object"}, {"additionalProperties", false}, {"properties", ordered_json::object()}};
        at = &items;
      } else {
        at = &(*at)["properties"][part];
      }
      i = next == std::string::npos ? pointer.size() : next;
    }
    return *at;
  };
  for (const KeyInfo& k : keys) {
    ordered_json& n = node(k.pointer);
    const ordered_json leaf = LeafSchema(k);
    if (k.type == "object" || (k.type == "array" && k.items == "object" && n.contains("items"))) {
      for (const auto& [field, value] : leaf.items()) {
        if (!n.contains(field)) n[field] = value;
      }
    } else {
      const ordered_json nested = n;  // elements may have been documented first
      n = leaf;
      if (nested.contains("items")) n["items"] = nested["items"];
    }
  }
  return root;
}

}  // namespace saa::reports
