#include "reports/report.h"

#include <algorithm>
#include <limits>
#include <set>
#include <stdexcept>

#include "engine/json_input.h"

namespace saa::reports {
namespace {

using engine::InputError;
using nlohmann::json;

[[noreturn]] void Fail(const std::string& source, const std::string& pointer, const std::string& rule) {
  throw InputError(source + ": " + pointer + ": " + rule);
}

std::uint64_t Unsigned(const json& parent, const std::string& key, const std::string& source, const std::string& at) {
  const auto it = parent.find(key);
  if (it == parent.end()) Fail(source, at + "/" + key, "missing");
  if (!it->is_number_unsigned()) Fail(source, at + "/" + key, "must be an integer >= 0, not " + it->dump());
  return it->get<std::uint64_t>();
}

// The document's "schema" and "version": `schema`, version 1 (a `kind` report, for messages).
void CheckSchema(const json& report, const std::string& source, const char* schema, const char* kind) {
  if (!report.is_object() || report.value("schema", json()) != schema) {
    throw InputError(source + ": not a " + schema + " file (its \"schema\" is not \"" + schema + "\")");
  }
  if (report.value("version", json()) != 1) Fail(source, "/version", std::string("this saa reads ") + kind + " version 1");
}

// One range [lo, hi) as a report writes it: a pair of encounter indices.
bool ReadRange(const json& r, runner::Ranges& out) {
  if (!r.is_array() || r.size() != 2 || !r[0].is_number_unsigned() || !r[1].is_number_unsigned()) return false;
  const auto lo = r[0].get<std::uint64_t>(), hi = r[1].get<std::uint64_t>();
  if (lo > hi) return false;
  out.emplace_back(lo, hi);
  return true;
}

runner::Ranges Covered(const json& report, const std::string& source) {
  runner::Ranges covered;
  if (report.contains("covered_ranges")) {
    const json& list = report.at("covered_ranges");
    if (!list.is_array()) Fail(source, "/covered_ranges", "must be a list of [lo, hi) ranges");
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (!ReadRange(list.at(i), covered) || (i > 0 && covered[i].first < covered[i - 1].second)) {
        Fail(source, "/covered_ranges/" + std::to_string(i), "must be a range [lo, hi) that starts after the one before it ends");
      }
    }
  } else if (report.contains("encounters_covered") && !report.at("encounters_covered").is_null()) {
    if (!ReadRange(report.at("encounters_covered"), covered)) Fail(source, "/encounters_covered", "must be a range [lo, hi)");
  }
  return covered;
}

}  // namespace

const AvoiderCounts& CampaignReport::Avoider(const std::string& name) const {
  std::string names;
  for (const AvoiderCounts& a : avoiders) {
    if (a.name == name) return a;
    names += (names.empty() ? "" : ", ") + a.name;
  }
  throw InputError(source + ": no avoider \"" + name + "\" in the report (it has " + (names.empty() ? "none" : names) + ")");
}

CampaignReport ParseCampaignReport(const json& report, const std::string& source) {
  CheckSchema(report, source, "saa.report", "report");
  CampaignReport r;
  r.source = source;
  if (!report.contains("campaign_hash") || !report["campaign_hash"].is_string())
    Fail(source, "/campaign_hash", "must be a string");
  r.campaign_hash = report["campaign_hash"].get<std::string>();
  r.seed = Unsigned(report, "seed", source, "");
  r.first_encounter = Unsigned(report, "first_encounter", source, "");
  r.encounters = Unsigned(report, "encounters", source, "");
  r.covered = Covered(report, source);
  if (!report.contains("avoiders") || !report["avoiders"].is_object()) Fail(source, "/avoiders", "must be an object");
  for (const auto& [name, a] : report["avoiders"].items()) {
    const std::string at = "/avoiders/" + name;
    if (!a.is_object()) Fail(source, at, "must be an object");
    AvoiderCounts counts;
    counts.name = name;
    counts.runs = Unsigned(a, "runs", source, at), counts.errors = Unsigned(a, "errors", source, at);
    counts.collisions = Unsigned(a, "collisions", source, at);
    if (!a.contains("failed_runs")) {
      Fail(source, at + "/failed_runs",
           "missing: a report of saa before 0.3.0, whose rates left failed runs out; run the campaign again");
    }
    counts.failed = Unsigned(a, "failed_runs", source, at);
    if (counts.errors > counts.runs) Fail(source, at + "/errors", "must not exceed runs = " + std::to_string(counts.runs));
    if (counts.collisions > counts.runs - counts.errors) {
      Fail(source, at + "/collisions", "must not exceed runs - errors = " + std::to_string(counts.runs - counts.errors));
    }
    if (counts.failed < counts.errors || counts.counted() > counts.runs) {
      Fail(source, at + "/failed_runs",
           "must lie between errors = " + std::to_string(counts.errors) +
               " and runs - collisions = " + std::to_string(counts.runs - counts.collisions));
    }
    std::set<std::uint64_t> seen;  // over both lists: an encounter collided or failed, not both
    const json& entry = a;         // a lambda may not capture a structured binding (C++20, clang 14)
    const auto encounters = [&](const char* key, std::uint64_t count, const char* what) {
      const json* list = entry.contains(key) ? &entry.at(key) : nullptr;
      if (!list || !list->is_array()) Fail(source, at + "/" + key, "must be an array");
      if (list->size() != count) {
        Fail(source, at + "/" + key,
             "lists " + std::to_string(list->size()) + " encounters for " + std::to_string(count) + " " + what);
      }
      std::vector<std::uint64_t> out;
      for (std::size_t i = 0; i < list->size(); ++i) {
        const json& k = list->at(i);
        if (!k.is_number_unsigned() || !seen.insert(k.get<std::uint64_t>()).second) {
          Fail(source, at + "/" + key + "/" + std::to_string(i), "must be a distinct encounter index, in neither list before");
        }
        out.push_back(k.get<std::uint64_t>());
      }
      return out;
    };
    counts.collided_encounters = encounters("collided_encounters", counts.collisions, "collisions");
    counts.failed_encounters = encounters("failed_encounters", counts.failed, "failed runs");
    r.avoiders.push_back(std::move(counts));
  }
  r.document = report;
  return r;
}

EstimateReport ParseEstimateReport(const json& report, const std::string& source) {
  CheckSchema(report, source, "saa.estimate", "estimate");
  for (const char* key : {"avoider", "method"}) {
    if (!report.contains(key) || !report[key].is_string()) Fail(source, std::string("/") + key, "must be a string");
  }
  EstimateReport r;
  r.source = source;
  r.avoider = report["avoider"].get<std::string>();
  try {
    r.method = sampler::EstimateMethodFromName(report["method"].get<std::string>());
  } catch (const std::invalid_argument& e) {
    Fail(source, "/method", e.what());
  }
  if (!report.contains("p") || !(report["p"].is_number() || report["p"].is_null()))
    Fail(source, "/p", "must be a number or null");
  if (report["p"].is_number()) {
    r.p = report["p"].get<double>();
    if (!(*r.p >= 0.0 && *r.p <= 1.0)) Fail(source, "/p", "must lie in [0, 1]");
  }
  const auto upper = report.find("upper95");
  if (upper == report.end() || !upper->is_number() || !(upper->get<double>() >= 0.0))
    Fail(source, "/upper95", "must be a number >= 0");
  r.upper95 = upper->get<double>();
  if (r.p && r.upper95 < *r.p) Fail(source, "/upper95", "must not be below p");
  r.runs = Unsigned(report, "runs", source, "");
  if (!report.contains("reliable") || !report["reliable"].is_boolean()) Fail(source, "/reliable", "must be true or false");
  r.reliable = report["reliable"].get<bool>();
  const auto warnings = report.find("warnings");
  if (warnings == report.end() || !warnings->is_array()) Fail(source, "/warnings", "must be an array of strings");
  for (std::size_t i = 0; i < warnings->size(); ++i) {
    if (!(*warnings)[i].is_string()) Fail(source, "/warnings/" + std::to_string(i), "must be a string");
    r.warnings.push_back((*warnings)[i].get<std::string>());
  }
  if (r.reliable != r.warnings.empty())
    Fail(source, "/reliable", r.reliable ? "must be false when there are warnings" : "must be true when there are no warnings");
  r.document = report;
  return r;
}

std::vector<std::uint64_t> AvoiderCounts::CountedEncounters() const {
  std::vector<std::uint64_t> all = collided_encounters;
  all.insert(all.end(), failed_encounters.begin(), failed_encounters.end());
  std::sort(all.begin(), all.end());
  return all;
}

CampaignReport ReadCampaignReport(const std::string& path) {
  return ParseCampaignReport(engine::ReadJsonFile(path, engine::kReportLimits), path);
}

namespace {

double NumberOrNan(const json& v, const std::string& source, const std::string& at) {
  if (v.is_null()) return std::numeric_limits<double>::quiet_NaN();
  if (!v.is_number()) Fail(source, at, "must be a number or null");
  return v.get<double>();
}

std::vector<double> Curve(const json& parent, const std::string& source, const std::string& at) {
  if (!parent.is_object() || !parent.contains("best_objective") || !parent["best_objective"].is_array()) {
    Fail(source, at + "/best_objective", "must be a list of numbers");
  }
  std::vector<double> out;
  const json& list = parent["best_objective"];
  for (std::size_t i = 0; i < list.size(); ++i)
    out.push_back(NumberOrNan(list[i], source, at + "/best_objective/" + std::to_string(i)));
  return out;
}

int SmallCount(const json& parent, const std::string& key, const std::string& source, const std::string& at) {
  const std::uint64_t v = Unsigned(parent, key, source, at);
  if (v > 1000000000) Fail(source, at + "/" + key, "must be at most 10^9");
  return static_cast<int>(v);
}

// A campaign or estimate report, by its "schema"; else the error says what `what` reads.
AnyReport ParseAnyReport(const json& j, const std::string& path, const std::string& what, const std::string& kinds) {
  const std::string schema =
      j.is_object() && j.contains("schema") && j["schema"].is_string() ? j["schema"].get<std::string>() : "";
  if (schema == "saa.report") return ParseCampaignReport(j, path);
  if (schema == "saa.estimate") return ParseEstimateReport(j, path);
  throw InputError(path + ": /schema: " + (schema.empty() ? std::string("missing") : "\"" + schema + "\"") + ": " + what + kinds);
}

}  // namespace

FalsifyReport ParseFalsifyReport(const json& report, const std::string& source) {
  CheckSchema(report, source, "saa.falsify", "falsification");
  FalsifyReport r;
  r.source = source;
  if (!report.contains("method") || !report["method"].is_string()) Fail(source, "/method", "must be a string");
  try {
    r.method = sampler::FalsifyMethodFromName(report["method"].get<std::string>());
  } catch (const std::invalid_argument& e) {
    Fail(source, "/method", e.what());
  }
  const auto avoiders = report.find("avoiders");
  if (avoiders == report.end() || !avoiders->is_array() || avoiders->empty() || avoiders->size() > 2) {
    Fail(source, "/avoiders", "must list one avoider, or two (A, B) for a differential search");
  }
  for (std::size_t i = 0; i < avoiders->size(); ++i) {
    if (!(*avoiders)[i].is_string()) Fail(source, "/avoiders/" + std::to_string(i), "must be a string");
    r.avoiders.push_back((*avoiders)[i].get<std::string>());
  }
  if (!report.contains("differential") || !report["differential"].is_boolean())
    Fail(source, "/differential", "must be true or false");
  r.differential = report["differential"].get<bool>();
  if (r.differential != (r.avoiders.size() == 2))
    Fail(source, "/avoiders", "a differential search names two avoiders, any other search one");
  r.runs = Unsigned(report, "runs", source, "");
  r.budget = Unsigned(report, "budget", source, "");
  r.starts = SmallCount(report, "starts", source, "");
  const auto curve = report.find("curve");
  if (curve == report.end() || !curve->is_object()) Fail(source, "/curve", "must be an object");
  r.curve_every = Unsigned(*curve, "every", source, "/curve");
  if (r.curve_every == 0) Fail(source, "/curve/every", "must be at least 1");
  r.curve = Curve(*curve, source, "/curve");
  if (curve->contains("instances")) {
    const json& list = (*curve)["instances"];
    if (!list.is_array()) Fail(source, "/curve/instances", "must be a list");
    for (std::size_t i = 0; i < list.size(); ++i) {
      const std::string at = "/curve/instances/" + std::to_string(i);
      FalsifyCurve c;
      c.instance = SmallCount(list[i], "instance", source, at);
      c.evaluations = Unsigned(list[i], "evaluations", source, at);
      c.every = Unsigned(list[i], "every", source, at);
      if (c.every == 0) Fail(source, at + "/every", "must be at least 1");
      c.best = Curve(list[i], source, at);
      r.instance_curves.push_back(std::move(c));
    }
  }
  const auto worst = report.find("worst");
  if (worst == report.end() || !worst->is_array()) Fail(source, "/worst", "must be a list");
  for (std::size_t i = 0; i < worst->size(); ++i) {
    const std::string at = "/worst/" + std::to_string(i);
    const json& w = (*worst)[i];
    if (!w.is_object()) Fail(source, at, "must be an object");
    FalsifyKept k;
    k.rank = SmallCount(w, "rank", source, at);
    k.run = Unsigned(w, "run", source, at);
    k.instance = SmallCount(w, "instance", source, at);
    if (!w.contains("objective")) Fail(source, at + "/objective", "missing");
    k.objective = NumberOrNan(w["objective"], source, at + "/objective");
    if (!w.contains("log_p") || !w["log_p"].is_number()) Fail(source, at + "/log_p", "must be a number");
    k.log_p = w["log_p"].get<double>();
    if (!w.contains("scores") || !w["scores"].is_object()) Fail(source, at + "/scores", "must be an object");
    for (const std::string& a : r.avoiders) {
      if (!w["scores"].contains(a)) Fail(source, at + "/scores/" + a, "missing");
      k.scores.emplace_back(a, NumberOrNan(w["scores"][a], source, at + "/scores/" + a));
    }
    if (!w.contains("config") || !w["config"].is_object()) Fail(source, at + "/config", "must be a scenario config (an object)");
    k.config = w["config"];
    r.worst.push_back(std::move(k));
  }
  r.document = report;
  return r;
}

AnyDocument ReadAnyDocument(const std::string& path, const std::string& what) {
  json j = engine::ReadJsonFile(path, engine::kReportLimits);
  if (j.is_object() && j.value("schema", json()) == "saa.falsify") return ParseFalsifyReport(j, path);
  return std::visit([](auto&& r) { return AnyDocument(std::move(r)); },
                    ParseAnyReport(j, path, what, " saa.report (campaign), saa.estimate and saa.falsify files"));
}

AnyReport ReadAnyReport(const std::string& path, const std::string& what) {
  return ParseAnyReport(engine::ReadJsonFile(path, engine::kReportLimits), path, what,
                        " saa.report (campaign) and saa.estimate files");
}

}  // namespace saa::reports
