#include "reports/report.h"

#include <set>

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
  if (!report.is_object() || report.value("schema", json()) != "saa.report") {
    throw InputError(source + ": not a saa.report file (its \"schema\" is not \"saa.report\")");
  }
  if (report.value("version", json()) != 1) Fail(source, "/version", "this saa reads report version 1");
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
    if (counts.errors > counts.runs) Fail(source, at + "/errors", "must not exceed runs = " + std::to_string(counts.runs));
    if (counts.collisions > counts.flights())
      Fail(source, at + "/collisions", "must not exceed runs - errors = " + std::to_string(counts.flights()));
    const json* list = a.contains("collided_encounters") ? &a.at("collided_encounters") : nullptr;
    if (!list || !list->is_array()) Fail(source, at + "/collided_encounters", "must be an array");
    if (list->size() != counts.collisions) {
      Fail(source, at + "/collided_encounters",
           "lists " + std::to_string(list->size()) + " encounters for " + std::to_string(counts.collisions) + " collisions");
    }
    std::set<std::uint64_t> seen;
    for (std::size_t i = 0; i < list->size(); ++i) {
      const json& k = list->at(i);
      if (!k.is_number_unsigned() || !seen.insert(k.get<std::uint64_t>()).second) {
        Fail(source, at + "/collided_encounters/" + std::to_string(i), "must be a distinct encounter index");
      }
      counts.collided_encounters.push_back(k.get<std::uint64_t>());
    }
    r.avoiders.push_back(std::move(counts));
  }
  r.document = report;
  return r;
}

EstimateReport ParseEstimateReport(const json& report, const std::string& source) {
  if (!report.is_object() || report.value("schema", json()) != "saa.estimate") {
    throw InputError(source + ": not a saa.estimate file (its \"schema\" is not \"saa.estimate\")");
  }
  if (report.value("version", json()) != 1) Fail(source, "/version", "this saa reads estimate version 1");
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
  r.document = report;
  return r;
}

CampaignReport ReadCampaignReport(const std::string& path) {
  return ParseCampaignReport(engine::ReadJsonFile(path, engine::kReportLimits), path);
}

AnyReport ReadAnyReport(const std::string& path, const std::string& what) {
  json j = engine::ReadJsonFile(path, engine::kReportLimits);
  const std::string schema =
      j.is_object() && j.contains("schema") && j["schema"].is_string() ? j["schema"].get<std::string>() : "";
  if (schema == "saa.report") return ParseCampaignReport(j, path);
  if (schema == "saa.estimate") return ParseEstimateReport(j, path);
  throw InputError(path + ": /schema: " + (schema.empty() ? std::string("missing") : "\"" + schema + "\"") + ": " + what +
                   " saa.report (campaign) and saa.estimate files");
}

}  // namespace saa::reports
