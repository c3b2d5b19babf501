#include "reports/failures.h"

#include <array>
#include <cmath>
#include <stdexcept>

namespace saa::reports {

using json = nlohmann::ordered_json;
using runner::EncounterRecord;
using runner::NumberOrNull;

void Tally::Add(bool collision, bool near_miss, double w) {
  ++runs;
  weight.Add(w);
  if (collision) ++collisions, collision_weight.Add(w);
  if (near_miss) ++near_misses, near_miss_weight.Add(w);
}

void Tally::Merge(const Tally& o) {
  runs += o.runs, collisions += o.collisions, near_misses += o.near_misses, induced += o.induced;
  weight.Add(o.weight), collision_weight.Add(o.collision_weight), near_miss_weight.Add(o.near_miss_weight);
}

std::string ApproachSector(double bearing_deg) {
  static constexpr std::array<const char*, 8> kSectors = {"ahead",  "ahead_right", "right", "behind_right",
                                                          "behind", "behind_left", "left",  "ahead_left"};
  if (!std::isfinite(bearing_deg)) return "never_in_range";
  const double turns = (bearing_deg + 22.5) / 45.0;
  const auto sector = static_cast<long long>(std::floor(turns)) % 8;
  return kSectors[static_cast<std::size_t>((sector + 8) % 8)];
}

void FailureAggregate::Add(const EncounterRecord& r, bool counted, bool near_miss, double weight) {
  if (counted || near_miss) {  // a record of saa before 0.4.0 has no cause: "unattributed"
    causes[r.cause.empty() ? "unattributed" : r.cause].Add(counted, near_miss, weight);
    if (!r.cause_detail.empty()) cause_details[r.cause + "/" + r.cause_detail].Add(counted, near_miss, weight);
  }
  by_class[r.object > 0 ? r.object_class : "no_object"].Add(counted, near_miss, weight);
  by_pilot[r.pilot].Add(counted, near_miss, weight);
  by_sector[r.object > 0 ? ApproachSector(r.approach_bearing_deg) : "no_object"].Add(counted, near_miss, weight);
  if (!counted || r.outcome == runner::Outcome::kError) return;
  if (std::isfinite(r.warning_time_s) && r.warning_time_s >= 0.0) {
    warning_time_s.Add(r.warning_time_s, weight);
  } else {
    ++collisions_without_alert;  // never a threat, or first one after the contact
  }
  omega_depth_m.Add(r.omega_depth_m, weight);
}

void FailureAggregate::NoteInduced(const EncounterRecord& r) {
  ++causes[r.cause.empty() ? "unattributed" : r.cause].induced;
  if (!r.cause_detail.empty()) ++cause_details[r.cause + "/" + r.cause_detail].induced;
}

void FailureAggregate::Merge(const FailureAggregate& o) {
  const auto merge = [](Tallies& mine, const Tallies& theirs) {
    for (const auto& [key, tally] : theirs) mine[key].Merge(tally);
  };
  merge(causes, o.causes), merge(cause_details, o.cause_details);
  merge(by_class, o.by_class), merge(by_pilot, o.by_pilot), merge(by_sector, o.by_sector);
  warning_time_s.Merge(o.warning_time_s);
  omega_depth_m.Merge(o.omega_depth_m);
  collisions_without_alert += o.collisions_without_alert;
}

namespace {

json RatesJson(const Tally& t, std::uint64_t runs, bool weighted) {
  const Interval rate = WilsonInterval(t.collisions, t.runs);
  json j = {{"runs", t.runs},
            {"collisions", t.collisions},
            {"collision_rate", t.runs ? json(static_cast<double>(t.collisions) / static_cast<double>(t.runs)) : json(nullptr)},
            {"collision_rate_ci95", {rate.lo, rate.hi}},
            {"near_misses", t.near_misses}};
  if (weighted) {
    // Under p: the group's share of runs, and its collision rate given the group.
    const double w = t.weight.Value();
    j["weighted"] = {{"share_of_runs", w / static_cast<double>(runs)},
                     {"collision_rate", w > 0.0 ? json(t.collision_weight.Value() / w) : json(nullptr)}};
  }
  return j;
}

json CauseJson(const Tally& t, std::uint64_t runs, std::uint64_t counted, bool weighted) {
  json j = {
      {"collisions", t.collisions},
      {"near_misses", t.near_misses},
      {"induced", t.induced},
      {"share_of_collisions", counted ? json(static_cast<double>(t.collisions) / static_cast<double>(counted)) : json(nullptr)}};
  if (weighted) {
    j["weighted"] = {{"collision_rate", t.collision_weight.Value() / static_cast<double>(runs)},
                     {"near_miss_rate", t.near_miss_weight.Value() / static_cast<double>(runs)}};
  }
  return j;
}

json DistributionJson(const Histogram& h, bool weighted) {
  const double normaliser = weighted ? h.total_mass() : 0.0;
  return {{"runs", h.total()},
          {"p05", NumberOrNull(h.Quantile(0.05, normaliser))},
          {"p50", NumberOrNull(h.Quantile(0.50, normaliser))},
          {"p95", NumberOrNull(h.Quantile(0.95, normaliser))},
          {"histogram", h.ToJson()}};
}

}  // namespace

void AddFailuresJson(const FailureAggregate& f, std::uint64_t runs, std::uint64_t counted, bool weighted, json& entry) {
  json causes = json::object();
  for (const auto& [cause, tally] : f.causes) {
    json c = CauseJson(tally, runs, counted, weighted);
    json details = json::object();
    const std::string prefix = cause + "/";
    for (const auto& [key, d] : f.cause_details) {
      if (key.compare(0, prefix.size(), prefix) == 0) details[key.substr(prefix.size())] = CauseJson(d, runs, counted, weighted);
    }
    if (!details.empty()) c["details"] = details;
    causes[cause] = c;
  }
  entry["causes"] = causes;
  json breakdowns = json::object();
  for (const auto& [name, tallies] : {std::pair<const char*, const Tallies*>{"object_class", &f.by_class},
                                      {"pilot", &f.by_pilot},
                                      {"approach_sector", &f.by_sector}}) {
    json groups = json::object();
    for (const auto& [key, tally] : *tallies) groups[key.empty() ? "unlabelled" : key] = RatesJson(tally, runs, weighted);
    breakdowns[name] = groups;
  }
  entry["breakdowns"] = breakdowns;
  entry["warning_time_s"] = DistributionJson(f.warning_time_s, weighted);
  entry["warning_time_s"]["collisions_without_alert"] = f.collisions_without_alert;
  entry["omega_depth_m"] = DistributionJson(f.omega_depth_m, weighted);
}

FailureAggregate FailuresFromJson(const nlohmann::json& e, const std::string& at) {
  const auto fail = [&](const std::string& where, const std::string& why) { return std::runtime_error(at + where + ": " + why); };
  const auto count = [&](const nlohmann::json& parent, const std::string& where, const char* key) {
    if (!parent.is_object() || !parent.contains(key)) throw fail(where + "/" + key, "missing");
    const nlohmann::json& v = parent.at(key);
    if (!v.is_number_unsigned()) throw fail(where + "/" + key, "must be an integer >= 0");
    return v.get<std::uint64_t>();
  };
  const auto object = [&](const nlohmann::json& parent, const std::string& where, const char* key) -> const nlohmann::json& {
    if (!parent.is_object() || !parent.contains(key) || !parent.at(key).is_object()) {
      throw fail(where + "/" + key, "missing (a report of saa before 0.4.0, without causes?)");
    }
    return parent.at(key);
  };
  // The unweighted tallies of a campaign: every weight 1.
  const auto tally = [&](const nlohmann::json& j, const std::string& where, bool is_cause) {
    Tally t;
    t.collisions = count(j, where, "collisions"), t.near_misses = count(j, where, "near_misses");
    if (is_cause) {
      t.induced = count(j, where, "induced");
      t.runs = t.collisions + t.near_misses;
    } else {
      t.runs = count(j, where, "runs");
    }
    if (t.collisions + (is_cause ? t.near_misses : 0) > t.runs) throw fail(where, "holds more collisions than runs");
    t.weight = ExactSum::FromTerms({static_cast<double>(t.runs)});
    t.collision_weight = ExactSum::FromTerms({static_cast<double>(t.collisions)});
    t.near_miss_weight = ExactSum::FromTerms({static_cast<double>(t.near_misses)});
    return t;
  };
  FailureAggregate f;
  for (const auto& [cause, c] : object(e, "", "causes").items()) {
    const std::string where = "/causes/" + cause;
    f.causes[cause] = tally(c, where, true);
    if (c.contains("details")) {
      for (const auto& [detail, d] : object(c, where, "details").items()) {
        f.cause_details[cause + "/" + detail] = tally(d, where + "/details/" + detail, true);
      }
    }
  }
  const nlohmann::json& breakdowns = object(e, "", "breakdowns");
  for (const auto& [name, tallies] : {std::pair<const char*, Tallies*>{"object_class", &f.by_class},
                                      {"pilot", &f.by_pilot},
                                      {"approach_sector", &f.by_sector}}) {
    const std::string where = std::string("/breakdowns/") + name;
    for (const auto& [key, t] : object(breakdowns, "/breakdowns", name).items()) {
      (*tallies)[key == "unlabelled" ? "" : key] = tally(t, where + "/" + key, false);
    }
  }
  const auto histogram = [&](const char* key, const Histogram& like) {
    const nlohmann::json& d = object(e, "", key);
    try {
      if (!d.contains("histogram")) throw std::runtime_error("missing");
      return Histogram::FromJson(d.at("histogram"), like);
    } catch (const std::runtime_error& ex) {
      throw fail(std::string("/") + key + "/histogram", ex.what());
    }
  };
  f.warning_time_s = histogram("warning_time_s", f.warning_time_s);
  f.omega_depth_m = histogram("omega_depth_m", f.omega_depth_m);
  f.collisions_without_alert = count(object(e, "", "warning_time_s"), "/warning_time_s", "collisions_without_alert");
  return f;
}

}  // namespace saa::reports
