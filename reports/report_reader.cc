#include "reports/report_reader.h"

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

}  // namespace

void CheckReport(const json& report, const std::string& source) {
  if (!report.is_object() || report.value("schema", json()) != "saa.report") {
    throw InputError(source + ": not a saa.report file (its \"schema\" is not \"saa.report\")");
  }
  if (report.value("version", json()) != 1) Fail(source, "/version", "this saa reads report version 1");
  if (!report.contains("campaign_hash") || !report["campaign_hash"].is_string())
    Fail(source, "/campaign_hash", "must be a string");
  for (const char* key : {"seed", "first_encounter", "encounters"}) Unsigned(report, key, source, "");
  if (!report.contains("avoiders") || !report["avoiders"].is_object()) Fail(source, "/avoiders", "must be an object");
  for (const auto& [name, a] : report["avoiders"].items()) {
    const std::string at = "/avoiders/" + name;
    if (!a.is_object()) Fail(source, at, "must be an object");
    const std::uint64_t runs = Unsigned(a, "runs", source, at), errors = Unsigned(a, "errors", source, at);
    const std::uint64_t collisions = Unsigned(a, "collisions", source, at);
    if (errors > runs) Fail(source, at + "/errors", "must not exceed runs = " + std::to_string(runs));
    if (collisions > runs - errors)
      Fail(source, at + "/collisions", "must not exceed runs - errors = " + std::to_string(runs - errors));
    const json* list = a.contains("collided_encounters") ? &a.at("collided_encounters") : nullptr;
    if (!list || !list->is_array()) Fail(source, at + "/collided_encounters", "must be an array");
    if (list->size() != collisions) {
      Fail(source, at + "/collided_encounters",
           "lists " + std::to_string(list->size()) + " encounters for " + std::to_string(collisions) + " collisions");
    }
    std::set<std::uint64_t> seen;
    std::size_t i = 0;
    for (std::size_t n = list->size(); i < n; ++i) {
      const json& k = list->at(i);
      if (!k.is_number_unsigned() || !seen.insert(k.get<std::uint64_t>()).second) {
        Fail(source, at + "/collided_encounters/" + std::to_string(i), "must be a distinct encounter index");
      }
    }
  }
}

void CheckEstimateReport(const json& report, const std::string& source) {
  if (!report.is_object() || report.value("schema", json()) != "saa.estimate") {
    throw InputError(source + ": not a saa.estimate file (its \"schema\" is not \"saa.estimate\")");
  }
  if (report.value("version", json()) != 1) Fail(source, "/version", "this saa reads estimate version 1");
  for (const char* key : {"avoider", "method"}) {
    if (!report.contains(key) || !report[key].is_string()) Fail(source, std::string("/") + key, "must be a string");
  }
  if (!report.contains("p") || !(report["p"].is_number() || report["p"].is_null())) Fail(source, "/p", "must be a number or null");
  if (report["p"].is_number() && !(report["p"].get<double>() >= 0.0 && report["p"].get<double>() <= 1.0)) {
    Fail(source, "/p", "must lie in [0, 1]");
  }
  const auto upper = report.find("upper95");
  if (upper == report.end() || !upper->is_number() || !(upper->get<double>() >= 0.0)) Fail(source, "/upper95", "must be a number >= 0");
  if (report["p"].is_number() && upper->get<double>() < report["p"].get<double>()) Fail(source, "/upper95", "must not be below p");
  Unsigned(report, "runs", source, "");
  if (!report.contains("reliable") || !report["reliable"].is_boolean()) Fail(source, "/reliable", "must be true or false");
}

json ReadReport(const std::string& path) {
  json report = engine::ReadJsonFile(path, engine::kReportLimits);
  CheckReport(report, path);
  return report;
}

}  // namespace saa::reports
