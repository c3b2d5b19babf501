// libFuzzer target: the report reader behind saa gate and saa compare. Any input may be
// rejected, but only with engine::InputError; an accepted report must give every field the
// gate and compare read, with counts the statistics accept.

#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "engine/json_input.h"
#include "reports/report_reader.h"
#include "reports/statistics.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json report = saa::engine::ParseJsonStrictly(text, "fuzz.json", saa::engine::kReportLimits);
    saa::reports::CheckReport(report, "fuzz.json");
    for (const auto& [name, a] : report["avoiders"].items()) {
      const auto n = a["runs"].get<std::uint64_t>() - a["errors"].get<std::uint64_t>();
      const auto k = a["collisions"].get<std::uint64_t>();
      const double upper = saa::reports::ClopperPearsonUpper(k, n, 0.95);
      if (!(upper >= 0.0 && upper <= 1.0)) std::abort();
      const auto list = a["collided_encounters"].get<std::vector<std::uint64_t>>();
      if (list.size() != k) std::abort();
    }
  } catch (const saa::engine::InputError&) {
  }
  return 0;
}
