#pragma once

// Reading saa's reports back, once and strictly: merge, gate, compare, sample and the pages
// read a report through these, so a damaged or hand-edited file is a clear input error naming
// the file, the JSON pointer and the rule, never a crash or a silently wrong number.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "runner/ranges.h"
#include "sampler/estimate.h"
#include "sampler/falsify.h"

namespace saa::reports {

/// One avoider's counts in a campaign report, checked to agree with each other.
struct AvoiderCounts {
  std::string name;
  std::uint64_t runs = 0, errors = 0, collisions = 0;
  /// Runs that diverged or failed without a collision: they count as collisions.
  std::uint64_t failed = 0;
  /// Which encounters collided, and which failed, in the report's order (distinct, disjoint).
  std::vector<std::uint64_t> collided_encounters, failed_encounters;
  /// Runs that count as collisions, the numerator of the collision rate (over every run).
  std::uint64_t counted() const { return collisions + failed; }
  /// The encounters that count as collisions, in increasing order.
  std::vector<std::uint64_t> CountedEncounters() const;
};

/// A campaign report (saa.report, version 1).
struct CampaignReport {
  std::string source;  ///< the file it was read from, for messages
  std::string campaign_hash;
  std::uint64_t seed = 0, first_encounter = 0, encounters = 0;
  /// The encounter ranges it holds: "covered_ranges", or the one range "encounters_covered"
  /// of a report that has no list.
  runner::Ranges covered;
  std::vector<AvoiderCounts> avoiders;  ///< in the report's order
  nlohmann::json document;              ///< the whole file, for what the fields above do not hold

  /// The avoider of that name; throws engine::InputError "SOURCE: no avoider "NAME" in the
  /// report" naming the ones it has.
  const AvoiderCounts& Avoider(const std::string& name) const;
};

/// An estimate report (saa.estimate, version 1).
struct EstimateReport {
  std::string source;
  std::string avoider;
  sampler::EstimateMethod method = sampler::EstimateMethod::kMc;
  std::optional<double> p;  ///< none: the estimate could not be made
  double upper95 = 1.0;     ///< one-sided 95 % upper bound on p
  std::uint64_t runs = 0;
  bool reliable = false;              ///< no warnings
  std::vector<std::string> warnings;  ///< why the estimate may not be trusted
  nlohmann::json document;
};

/// One instance's convergence curve in a falsification report.
struct FalsifyCurve {
  int instance = 0;
  std::uint64_t evaluations = 0, every = 1;
  std::vector<double> best;  ///< NaN where the report has null
};

/// One kept encounter of a falsification report.
struct FalsifyKept {
  int rank = 0, instance = 0;
  std::uint64_t run = 0;
  double objective = 0.0, log_p = 0.0;  ///< objective NaN where null (a diverged flight)
  std::vector<std::pair<std::string, double>> scores;  ///< per avoider, NaN where null
  nlohmann::json config;                               ///< a replayable scenario
};

/// A falsification report (saa.falsify, version 1).
struct FalsifyReport {
  std::string source;
  sampler::FalsifyMethod method = sampler::FalsifyMethod::kCrs2;
  std::vector<std::string> avoiders;  ///< one, or A and B of a differential search
  bool differential = false;
  std::uint64_t runs = 0, budget = 0;
  int starts = 1;
  std::uint64_t curve_every = 1;
  std::vector<double> curve;                ///< the search's best objective, instances interleaved
  std::vector<FalsifyCurve> instance_curves;  ///< empty in a report written before they existed
  std::vector<FalsifyKept> worst;           ///< lowest objective first
  nlohmann::json document;
};

/// Checks `report` as a campaign report and reads it. Throws engine::InputError
/// "SOURCE: /json/pointer: rule".
CampaignReport ParseCampaignReport(const nlohmann::json& report, const std::string& source);
/// Checks `report` as an estimate report and reads it.
EstimateReport ParseEstimateReport(const nlohmann::json& report, const std::string& source);

/// Checks `report` as a falsification report and reads it.
FalsifyReport ParseFalsifyReport(const nlohmann::json& report, const std::string& source);

/// Reads a campaign report file (engine::ReadJsonFile with the report limits).
CampaignReport ReadCampaignReport(const std::string& path);

/// A report of either kind, by its "schema".
using AnyReport = std::variant<CampaignReport, EstimateReport>;
/// Reads a campaign or estimate report file; any other file (a falsification report, a
/// journal) is an engine::InputError naming its schema and what `what` reads.
AnyReport ReadAnyReport(const std::string& path, const std::string& what);

/// A report of any kind saa writes: what the pages draw.
using AnyDocument = std::variant<CampaignReport, EstimateReport, FalsifyReport>;
/// Reads a campaign, estimate or falsification report file; any other file is an
/// engine::InputError naming its schema and what `what` reads.
AnyDocument ReadAnyDocument(const std::string& path, const std::string& what);

}  // namespace saa::reports
