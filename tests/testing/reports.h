#pragma once

#include <nlohmann/json.hpp>

namespace saa::testing {

/// A report without what legitimately differs between runs of one campaign: wall time,
/// threads and solve times.
inline nlohmann::json Comparable(nlohmann::json report) {
  report.erase("wall_time_s");
  report.erase("threads");
  for (auto& [name, a] : report["avoiders"].items()) a.erase("solve_time_us");
  return report;
}

}  // namespace saa::testing
