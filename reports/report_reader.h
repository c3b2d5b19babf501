#pragma once

// Reading campaign reports back (for gate and compare): strictly, and checked for the fields
// the readers use, so a damaged or hand-edited report is a clear input error, not a crash.

#include <nlohmann/json.hpp>
#include <string>

namespace saa::reports {

/// Checks that `report` is a saa.report (version 1) whose avoiders each carry consistent
/// counts: unsigned runs, errors and collisions with errors <= runs and collisions <=
/// runs - errors, and collided_encounters listing `collisions` distinct encounter indices.
/// Throws engine::InputError "SOURCE: /json/pointer: rule".
void CheckReport(const nlohmann::json& report, const std::string& source);

/// Checks that `report` is a saa.estimate (version 1) with the fields gate reads: avoider,
/// method, p in [0, 1] (or null), upper95 >= p, runs and reliable.
void CheckEstimateReport(const nlohmann::json& report, const std::string& source);

/// Reads a report file (engine::ReadJsonFile with the report limits) and checks it.
nlohmann::json ReadReport(const std::string& path);

}  // namespace saa::reports
