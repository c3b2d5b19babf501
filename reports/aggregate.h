#pragma once

// What a set of runs sums to: per avoider, counts, histograms and exact sums that merge
// exactly, so the aggregate of any encounter ranges merged is that of one run over their union.

#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "reports/failures.h"
#include "reports/histogram.h"
#include "reports/sensitivity.h"
#include "reports/statistics.h"
#include "runner/record.h"

namespace saa::reports {

/// Everything aggregated for one avoider over the encounters run. Every statistic takes a
/// weight per run (1 in a campaign; p/q in an importance-sampling stage): counts stay counts,
/// and the weighted sums beside them give the rates, means and percentiles under p. Every part
/// merges exactly (integer counts, exact sums, maxima, sorted lists), so aggregates of disjoint
/// encounter sets merge into the aggregate of their union, whatever the order.
struct AvoiderAggregate {
  std::string name;
  std::uint64_t runs = 0, collisions = 0, diverged = 0, errors = 0;
  /// Runs that diverged or failed without a collision: counted as collisions in every rate,
  /// bound and test, and listed beside the collisions.
  std::uint64_t failed = 0;
  /// Runs that stayed clear by less than the margin: 0 <= min R_d < near_miss_m, no failure.
  double near_miss_m = 0.5;
  std::uint64_t near_misses = 0;
  std::uint64_t induced = 0, resolved = 0;  ///< vs `none` on the same encounter (if none flew)
  ExactSum min_rd_sum_m;
  Histogram min_rd_m{-5.0, 0.05, 1000};  // −5 … 45 m in 5 cm bins
  std::uint64_t avoid_runs = 0;          // runs that entered AVOID
  ExactSum overshoot_sum_mps;
  double overshoot_max_mps = -std::numeric_limits<double>::infinity();
  Histogram overshoot_mps{-1.5, 0.01, 700};  // −1.5 … 5.5 m/s in 1 cm/s bins
  ExactSum time_in_avoid_sum_s, time_in_coast_sum_s;
  std::uint64_t interventions_sum = 0;  ///< AVOID episodes (PILOT → AVOID), summed over runs
  /// Runs that entered AVOID where the pilot alone, on the same encounter, passes clear by at
  /// least the near-miss margin: interventions the pilot did not need (fed by the caller, which
  /// has the pilot's run; 0 when `none` did not fly).
  std::uint64_t unnecessary = 0;
  ExactSum unnecessary_weight;
  ExactSum path_deviation_sum_m;
  Histogram path_deviation_m{0.0, 0.05, 1000};  // 0 … 50 m in 5 cm bins
  double path_deviation_max_m = 0.0;
  Histogram solve_time_us{-2.0, 0.02, 400, true};  // 0.01 µs … 1e6 µs, 50 bins a decade (by run mean)
  double solve_time_max_us = 0.0;
  std::uint64_t solver_failures = 0, solver_stopped = 0;
  std::map<std::string, std::uint64_t> solver_statuses;  ///< summed over runs: merges exactly
  std::vector<std::uint64_t> collided_encounters;        ///< sparse: which encounters collided (for pairing)
  std::vector<std::uint64_t> failed_encounters;          ///< sparse: which encounters failed (for pairing)
  ExactSum simulated_s;
  // Weighted sums (equal to the counts and sums above when every weight is 1).
  bool weighted = false;
  ExactSum weight_sum, collision_weight, min_rd_weighted_sum_m, avoid_weight, overshoot_weighted_sum_mps, near_miss_weight;
  FailureAggregate failures;  ///< causes, breakdowns, warning time and depth into Ω
  /// Which model components drive the collisions; fed by the caller, which knows each run's x
  /// (AddEncounter).
  SensitivityAggregate sensitivity;

  /// Runs that count as collisions: collisions and failed runs, the numerator of every rate.
  std::uint64_t counted() const { return collisions + failed; }
  void Add(const runner::EncounterRecord& r, double r_max_mps, double weight = 1.0);
  /// Compares run r with the pilot alone's run on the same encounter (`none`'s record): an
  /// intervention it did not need is counted in `unnecessary`.
  void AddPilotComparison(const runner::EncounterRecord& r, const runner::EncounterRecord& pilot_alone, double weight = 1.0);
  /// The run's encounter, at x of the model's `layout`, for the sensitivity ranking.
  void AddEncounter(const sampler::Layout& layout, const sampler::ParameterVector& x, const runner::EncounterRecord& r,
                    double weight = 1.0) {
    sensitivity.Add(layout, x, r.CountsAsCollision(), weight);
  }
  /// Adds the aggregate of a disjoint set of encounters of the same campaign; throws
  /// std::invalid_argument when its near-miss margin is another.
  void Merge(const AvoiderAggregate& other);
};

/// One avoider's entry of a report. Weighted aggregates carry, beside the counts, "weighted":
/// the rates, means and percentiles under p, each run counting weight / runs. "sums" and the
/// histograms carry what a merge needs to rebuild the aggregate exactly.
nlohmann::ordered_json AvoiderAggregateJson(const AvoiderAggregate& a);
/// The aggregate behind an unweighted report entry (AvoiderAggregateJson's output); throws
/// std::runtime_error "POINTER: reason" for an entry that does not carry it.
AvoiderAggregate AvoiderAggregateFromJson(const nlohmann::json& entry, const std::string& name);

/// The report's "avoiders" object: each aggregate's entry, with the comparison against `none`
/// (risk ratio, induced and resolved collisions, McNemar) when none flew.
nlohmann::ordered_json AvoidersReportJson(const std::vector<AvoiderAggregate>& aggregates);

}  // namespace saa::reports
