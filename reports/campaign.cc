#include "reports/campaign.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "reports/text.h"
#include "runner/cause.h"
#include "runner/output_file.h"
#include "runner/versions.h"

namespace saa::reports {

using json = nlohmann::ordered_json;
using runner::EncounterRecord;

CampaignResult RunCampaign(const sampler::CampaignConfig& c, const RunOptions& options) {
  const std::size_t n_avoiders = c.avoiders.size();
  CampaignResult result;
  for (const std::string& name : c.avoiders) {
    AvoiderAggregate a;
    a.name = name;
    a.near_miss_m = c.near_miss_m;
    result.avoiders.push_back(std::move(a));
  }
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  const auto none = std::find(c.avoiders.begin(), c.avoiders.end(), "none");
  const int none_index = none == c.avoiders.end() ? -1 : static_cast<int>(none - c.avoiders.begin());
  // Opened before any work: a destination that cannot be written fails now.
  std::unique_ptr<runner::OutputFile> records;
  if (!options.records.empty()) records = std::make_unique<runner::OutputFile>(options.records);
  // Sums in encounter order: identical for any thread count, executor and interruption.
  static_cast<runner::CampaignRun&>(result) =
      runner::FlyCampaign(c, options, [&](std::uint64_t, const std::vector<EncounterRecord>& block) {
        for (std::size_t i = 0; i < block.size() / n_avoiders; ++i) {
          const EncounterRecord* row = &block[i * n_avoiders];
          const bool none_collided = none_index >= 0 && row[none_index].CountsAsCollision();
          // The encounter's point of the model, for the sensitivity ranking: built again here
          // (microseconds, against the milliseconds of its flights), wherever it was flown.
          const sampler::ParameterVector x = sampler::DrawEncounter(c, row[0].encounter).x;
          for (std::size_t a = 0; a < n_avoiders; ++a) {
            AvoiderAggregate& agg = result.avoiders[a];
            agg.Add(row[a], c.base.avoider.r_max_mps);
            agg.AddEncounter(layout, x, row[a]);
            if (none_index >= 0) agg.AddPilotComparison(row[a], row[none_index]);
            if (none_index >= 0 && static_cast<int>(a) != none_index) {
              const bool induced = row[a].CountsAsCollision() && !none_collided;
              agg.induced += induced;
              if (induced) agg.failures.NoteInduced(row[a]);
              agg.resolved += !row[a].CountsAsCollision() && none_collided;
            }
            if (records) records->Write(runner::RecordToJson(row[a], c.avoiders).dump() + "\n");
            if (options.keep) options.keep(row[a]);
          }
        }
      });
  if (records) records->Commit();
  return result;
}

json EncounterConfigJson(const sampler::CampaignConfig& c, const sampler::Encounter& e, std::uint64_t k,
                         const std::string& description, const std::string& avoider) {
  json j = {{"description", description}};
  j["encounter_model"] = {{"campaign_hash", runner::CampaignHash(c)},
                          {"seed", c.seed},
                          {"encounter", k},
                          {"log_p", e.x.log_p},
                          {"x", sampler::ParametersToJson(sampler::ModelLayout(c.distribution), e.x)}};
  engine::Config flown = e.config;
  if (!avoider.empty()) flown.avoider.name = avoider;
  const json sections = engine::ConfigToJson(flown);  // outlives the loop
  for (const auto& [key, value] : sections.items()) j[key] = value;
  return j;
}

json SampledEncounterJson(const sampler::CampaignConfig& c, std::uint64_t k) {
  return EncounterConfigJson(c, sampler::DrawEncounter(c, k), k,
                             "encounter " + std::to_string(k) + " of campaign " + runner::CampaignHash(c) + " (seed " +
                                 std::to_string(c.seed) + "); replay with saa replay FILE --avoider NAME");
}

json CampaignReportJson(const sampler::CampaignConfig& c, const CampaignResult& r) {
  const json avoiders = AvoidersReportJson(r.avoiders);
  double simulated = 0.0;
  for (const AvoiderAggregate& a : r.avoiders) simulated += a.simulated_s.Value();
  json ranges = json::array();
  for (const auto& [lo, hi] : r.covered) ranges.push_back({lo, hi});
  json covered = r.covered.size() > 1 ? json(nullptr) : r.covered.empty() ? json{c.first, c.first} : ranges[0];
  json report = {
      {"schema", "saa.report"},
      {"version", 1},
      {"tool_version", runner::ToolVersion()},
      {"tool_commit", runner::ToolCommit()},
      {"campaign_hash", runner::CampaignHash(c)},
      {"seed", c.seed},
      {"first_encounter", c.first},
      {"encounters", r.encounters_done},
      {"encounters_requested", c.encounters},
      {"complete", r.encounters_done == c.encounters},
      {"encounters_covered", covered},
      {"covered_ranges", ranges},
      {"interrupted", r.interrupted},
      {"threads", r.threads},
      {"wall_time_s", r.wall_time_s},
      {"simulated_s", simulated},
      {"avoiders", avoiders},
      {"plugins", runner::PluginsJson(c.avoiders)},
      {"config", sampler::CampaignToJson(c)},
  };
  if (!r.builds.empty()) report["builds"] = runner::BuildsJson(r.builds);  // a journal of other builds was resumed
  if (!r.shard.whole()) {
    const std::uint64_t shard_encounters = runner::ShardEncounters(c, r.shard);
    report["shard"] = {{"index", r.shard.index},
                       {"count", r.shard.count},
                       {"layout", r.shard.contiguous ? "contiguous" : "interleaved"},
                       {"encounters", shard_encounters},
                       {"complete", r.encounters_done == shard_encounters}};
  }
  return report;
}

std::string CampaignSummaryTable(const sampler::CampaignConfig& c, const CampaignResult& r) {
  return CampaignSummaryTable(CampaignReportJson(c, r));
}

std::string CampaignSummaryTable(const json& report) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-14s %6s %5s %5s %-24s %-20s %8s %8s %9s %17s %8s %5s\n", "avoider", "runs", "coll", "near",
                "collision rate [95% CI]", "risk ratio vs none", "minRd p5", "p50", "ovr p95", "solve us p50/p99", "fallback",
                "div");
  out += line;
  for (const auto& [name, a] : report["avoiders"].items()) {
    const double rate = a["collision_rate"].is_number() ? a["collision_rate"].get<double>() : NAN;
    char rr[64] = "-";
    if (a.contains("risk_ratio_vs_none")) {
      std::snprintf(rr, sizeof rr, "%.2f [%.2f, %.2f]", a["risk_ratio_vs_none"]["value"].get<double>(),
                    a["risk_ratio_vs_none"]["ci95"][0].get<double>(), a["risk_ratio_vs_none"]["ci95"][1].get<double>());
    }
    const auto num = [](const json& v) { return v.is_number() ? v.get<double>() : NAN; };
    std::snprintf(line, sizeof line,
                  "%-14s %6llu %5llu %5llu %6.3f [%.3f, %.3f]    %-20s %7.2fm %7.2fm %6.2fm/s %8.1f/%-8.1f %8llu %5llu\n",
                  name.c_str(), static_cast<unsigned long long>(a["runs"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(a["collisions"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(a.value("near_misses", std::uint64_t{0})), rate,
                  a["collision_rate_ci95"][0].get<double>(), a["collision_rate_ci95"][1].get<double>(), rr,
                  num(a["min_rd_m"]["p05"]), num(a["min_rd_m"]["p50"]), num(a["velocity_overshoot_mps"]["p95"]),
                  num(a["solve_time_us"]["p50"]), num(a["solve_time_us"]["p99"]),
                  static_cast<unsigned long long>(a["solver_failures"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(a["diverged"].get<std::uint64_t>()));
    out += line;
  }
  for (const auto& [name, a] : report["avoiders"].items()) {
    if (const std::uint64_t failed = a.value("failed_runs", std::uint64_t{0}); failed > 0) {
      out += Format("%s: %llu diverged or failed run(s) without a collision count as collisions in its rate\n", name.c_str(),
                    static_cast<unsigned long long>(failed));
    }
  }
  std::vector<std::pair<std::string, nlohmann::json>> columns;
  for (const auto& [name, a] : report["avoiders"].items()) columns.emplace_back(name, nlohmann::json::parse(a.dump()));
  out += CauseTable(columns);
  return out;
}

std::string CauseTable(const std::vector<std::pair<std::string, nlohmann::json>>& columns) {
  std::vector<std::string> rows;
  for (int i = 0; i < runner::kCauses; ++i) rows.emplace_back(runner::ToString(static_cast<runner::Cause>(i)));
  rows.emplace_back("unattributed");
  const auto cell = [](const nlohmann::json& entry, const std::string& cause, const char* field) -> std::uint64_t {
    if (!entry.contains("causes") || !entry["causes"].contains(cause)) return 0;
    return entry["causes"][cause].value(field, std::uint64_t{0});
  };
  std::size_t width = 12;
  for (const auto& [name, entry] : columns) width = std::max(width, name.size() + 2);
  std::string out = Format("\n%-22s", "cause (coll/near)");
  bool any_cause = false;
  for (const auto& [name, entry] : columns) {
    out += Format("%*s", static_cast<int>(width), name.c_str());
    any_cause = any_cause || (entry.contains("causes") && !entry["causes"].empty());
  }
  if (!any_cause) return "";
  out += "\n";
  for (const std::string& cause : rows) {
    std::string line = Format("%-22s", cause.c_str());
    bool any = false;
    for (const auto& [name, entry] : columns) {
      const std::uint64_t c = cell(entry, cause, "collisions"), n = cell(entry, cause, "near_misses");
      any = any || c > 0 || n > 0;
      line += Format("%*s", static_cast<int>(width), (std::to_string(c) + "/" + std::to_string(n)).c_str());
    }
    if (any) out += line + "\n";
  }
  return out + "(why each run failed: docs/failures.md; the records hold each run's cause and evidence)\n";
}

}  // namespace saa::reports
