#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "testing/files.h"

namespace saa::testing {

/// A report without what legitimately differs between runs of one campaign: wall time,
/// threads and solve times.
inline nlohmann::json Comparable(nlohmann::json report) {
  report.erase("wall_time_s");
  report.erase("threads");
  for (auto& [name, a] : report["avoiders"].items()) a.erase("solve_time_us");
  return report;
}

/// A records file's lines without their solve times (wall-clock measurements). With `point`
/// >= 0: a sweep's records of that point only, without the point.
inline std::vector<nlohmann::json> ComparableRecords(const std::string& path, int point = -1) {
  std::vector<nlohmann::json> out;
  for (const std::string& line : Lines(path)) {
    nlohmann::json r = nlohmann::json::parse(line);
    if (point >= 0 && r.at("point") != point) continue;
    r.erase("point"), r.erase("solve_time_mean_us"), r.erase("solve_time_max_us");
    out.push_back(r);
  }
  return out;
}

}  // namespace saa::testing
