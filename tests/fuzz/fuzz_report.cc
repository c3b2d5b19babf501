// libFuzzer target: the report reader behind saa gate and saa compare. Any input may be
// rejected, but only with engine::InputError; an accepted report must give every field the
// gate and compare read, with counts the statistics accept.

#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "engine/json_input.h"
#include "reports/report.h"
#include "reports/statistics.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json report = saa::engine::ParseJsonStrictly(text, "fuzz.json", saa::engine::kReportLimits);
    const saa::reports::CampaignReport r = saa::reports::ParseCampaignReport(report, "fuzz.json");
    if (r.avoiders.size() != report["avoiders"].size()) std::abort();
    for (const saa::reports::AvoiderCounts& a : r.avoiders) {
      // The typed fields are the document's, and the statistics accept them.
      const auto& entry = report["avoiders"][a.name];
      if (entry["runs"].get<std::uint64_t>() != a.runs || entry["errors"].get<std::uint64_t>() != a.errors) std::abort();
      const double upper = saa::reports::ClopperPearsonUpper(a.counted(), a.runs, 0.95);
      if (!(upper >= 0.0 && upper <= 1.0)) std::abort();
      if (a.collided_encounters.size() != a.collisions) std::abort();
      if (entry["collided_encounters"].get<std::vector<std::uint64_t>>() != a.collided_encounters) std::abort();
      if (a.CountedEncounters().size() != a.counted() || a.counted() > a.runs) std::abort();
    }
  } catch (const saa::engine::InputError&) {
  }
  return 0;
}
