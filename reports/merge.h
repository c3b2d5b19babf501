#pragma once

// saa merge: campaign reports of disjoint encounter sets (shards, --first ranges, merged
// reports) combined into the report one run over their union writes. Every statistic of a
// report merges exactly (reports/aggregate.h: counts, histograms, exact sums, maxima, sorted
// lists), so the merged report equals the single run's field for field, timing aside.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "runner/ranges.h"

namespace saa::reports {

struct MergeResult {
  nlohmann::ordered_json report;
  runner::Ranges covered, missing;  ///< of the campaign's [first, first + encounters_requested)
};

/// Merges the reports in `paths`. Throws engine::InputError, naming the file and why, when a
/// part is not a report saa can merge (not a report, a weighted aggregate, a report without
/// merge data, an entry that disagrees with its own data), when parts are of different
/// campaigns (campaign hash, seed, range, avoiders, config, plugins or tool version differ),
/// when two parts hold the same encounter, and, unless `allow_partial`, when encounters of the
/// campaign are missing (listed). With allow_partial the report is marked incomplete and lists
/// the ranges it covers.
MergeResult MergeReports(const std::vector<std::string>& paths, bool allow_partial);

}  // namespace saa::reports
