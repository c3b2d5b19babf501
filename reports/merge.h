#pragma once

// saa merge: campaign reports of disjoint encounter sets (shards, --first ranges, merged
// reports) combined into the report one run over their union writes. Every statistic of a
// report merges exactly (reports/aggregate.h: counts, histograms, exact sums, maxima, sorted
// lists), so the merged report equals the single run's field for field, timing aside.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "runner/output_file.h"
#include "runner/ranges.h"

namespace saa::reports {

struct MergeResult {
  nlohmann::ordered_json report;
  runner::Ranges covered, missing;  ///< of the campaign's [first, first + encounters_requested)
  std::vector<std::string> avoiders;       ///< the campaign's, in its order
  std::vector<runner::Ranges> part_ranges;  ///< the encounters each part holds, in the order given
};

/// Merges the reports in `paths`. Throws engine::InputError, naming the file and why, when a
/// part is not a report saa can merge (not a report, a weighted aggregate, a report without
/// merge data, an entry that disagrees with its own data), when parts are of different
/// campaigns (campaign hash, seed, range, avoiders, config, plugins or tool version differ),
/// when two parts hold the same encounter, and, unless `allow_partial`, when encounters of the
/// campaign are missing (listed). With allow_partial the report is marked incomplete and lists
/// the ranges it covers.
MergeResult MergeReports(const std::vector<std::string>& paths, bool allow_partial);

/// A report to merge, already read: where it came from (for messages), and its document.
struct ReportPart {
  std::string where;
  nlohmann::ordered_json report;
};
/// Reads a report file strictly (size, depth, duplicate keys), in its key order.
ReportPart ReadReportPart(const std::string& path);
/// MergeReports over reports already read (a sweep's parts hold one per point).
MergeResult MergeReportParts(const std::vector<ReportPart>& parts, bool allow_partial);

/// Writes the records file of the merged campaign to `out`: every line of the parts' records
/// files, in encounter order and, within an encounter, in the campaign's avoider order, as one
/// run over the parts' union writes them. `records[i]` is the records file of `parts[i]`, the
/// i-th report MergeReports read into `m`. Each line is copied as it is. Throws
/// engine::InputError, naming the file and line, when a records file is not its part's: a line
/// that is not a record, an encounter or avoider out of place, a line missing or left over.
/// Nothing is committed to `out`: the caller commits it once the records and the report are
/// both whole.
void MergeRecords(const MergeResult& m, const std::vector<std::string>& parts, const std::vector<std::string>& records,
                  runner::OutputFile& out);

/// Where the records of the part report `part` are looked for when none are named: beside it,
/// its name with ".json" replaced by ".jsonl" (parts/part-3.json: parts/part-3.jsonl).
std::string RecordsBeside(const std::string& part);

}  // namespace saa::reports
