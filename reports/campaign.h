#pragma once

// A campaign's report: every avoider's aggregate over the encounters the runner flew
// (runner/campaign.h), the comparison with the pilot alone, and the report document.

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "reports/aggregate.h"
#include "runner/campaign.h"
#include "sampler/sampler.h"

namespace saa::reports {

struct RunOptions : runner::FlyOptions {
  std::string records;  ///< write every EncounterRecord as JSON lines (atomically, at the end)
  /// When set: called with every EncounterRecord, in the records file's order (encounter-major,
  /// avoider-minor), from the calling thread.
  std::function<void(const runner::EncounterRecord&)> keep;
};

/// What the runner covered (which encounters, from the journal or flown, interrupted or not),
/// and every avoider's aggregate over it.
struct CampaignResult : runner::CampaignRun {
  std::vector<AvoiderAggregate> avoiders;
};

/// Flies every avoider through encounters [first, first + encounters) (runner::FlyCampaign)
/// and sums each block in encounter order, so results are identical for any thread count,
/// executor and resume. A throwing or diverging run is an outcome, never a crash. Throws
/// engine::InputError for a journal that is not this campaign's, OutputError for a journal or
/// records file that cannot be written (both before any run).
CampaignResult RunCampaign(const sampler::CampaignConfig& c, const RunOptions& options);

/// Encounter k of campaign c as a replayable scenario config: `description`, the
/// `encounter_model` record (campaign hash, seed, k, log p, x: where it came from, and what a
/// campaign's "x" takes back), then the engine sections; flown by `avoider` when one is named.
nlohmann::ordered_json EncounterConfigJson(const sampler::CampaignConfig& c, const sampler::Encounter& e, std::uint64_t k,
                                           const std::string& description, const std::string& avoider = {});

/// Encounter k of campaign c drawn from its model, as `saa sample --encounter K` prints it: a
/// replayable scenario config whose description says where it came from.
nlohmann::ordered_json SampledEncounterJson(const sampler::CampaignConfig& c, std::uint64_t k);

/// The report document ("schema": "saa.report", "version": 1). "complete" is false for a
/// partial run or a shard; "covered_ranges" lists the encounter ranges it holds (and
/// "encounters_covered" is the one range [lo, hi), or null when there are several).
nlohmann::ordered_json CampaignReportJson(const sampler::CampaignConfig& c, const CampaignResult& r);

/// One row per avoider for a person.
std::string CampaignSummaryTable(const sampler::CampaignConfig& c, const CampaignResult& r);
/// The causes of each column's counted collisions and near misses ("collisions/near misses"),
/// in the decision list's order, a column per (header, avoider entry of a report); empty when
/// no entry has causes.
std::string CauseTable(const std::vector<std::pair<std::string, nlohmann::json>>& columns);
std::string CampaignSummaryTable(const nlohmann::ordered_json& report);

}  // namespace saa::reports
