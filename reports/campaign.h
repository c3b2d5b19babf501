#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sampler/sampler.h"

namespace saa::reports {

/// One avoider's flight through one encounter: the metrics of SPEC §9.
struct EncounterRecord {
  std::uint64_t encounter = 0;
  int avoider = 0;  ///< index into CampaignConfig::avoiders
  std::string outcome = "ok";  ///< "ok", "diverged" or "error"
  std::string reason;          ///< why, for diverged and error
  bool collision = false;
  double min_rd_m = std::numeric_limits<double>::quiet_NaN();
  double first_collision_s = std::numeric_limits<double>::quiet_NaN();
  double max_speed_in_avoid_mps = std::numeric_limits<double>::quiet_NaN();  ///< NaN: never in AVOID
  double time_in_avoid_s = 0.0, time_in_coast_s = 0.0;
  std::int64_t interventions = 0, mode_changes = 0;
  double first_trigger_s = std::numeric_limits<double>::quiet_NaN();
  std::int64_t solves = 0, solver_failures = 0;  ///< failures: solves that used the avoider's fallback
  std::int64_t solver_stopped = 0;              ///< solves stopped at an effort limit (best point used)
  /// The avoider's raw solver statuses (e.g. Ipopt's) with their counts, those seen only.
  std::vector<std::pair<std::string, std::int64_t>> solver_statuses;
  double solve_time_mean_us = 0.0, solve_time_max_us = 0.0;
  double simulated_s = 0.0;

  bool operator==(const EncounterRecord&) const;
};
nlohmann::ordered_json RecordToJson(const EncounterRecord& r, const std::vector<std::string>& avoiders);
EncounterRecord RecordFromJson(const nlohmann::json& j, const std::vector<std::string>& avoiders);

/// Fixed-bin histogram with integer counts: merges exactly, quantiles to within a bin. Given a
/// weight other than 1, it also sums each bin's weight (`mass`), and its quantiles are then
/// those of the weighted distribution: an importance-sampled run's values under the nominal
/// model.
struct Histogram {
  double lo = 0.0, width = 1.0;
  bool log10 = false;  ///< bins in log10(x) (x > 0)
  std::vector<std::int64_t> counts;
  std::int64_t underflow = 0, overflow = 0;
  bool weighted = false;
  std::vector<double> mass;  ///< weighted: the sum of weights in each bin
  double underflow_mass = 0.0, overflow_mass = 0.0;

  Histogram() = default;
  Histogram(double lo_, double width_, int bins, bool log = false) : lo(lo_), width(width_), log10(log), counts(bins, 0) {}
  void Add(double x, double weight = 1.0);
  std::int64_t total() const;
  double total_mass() const;  ///< the sum of weights (the count when unweighted)
  /// The q-quantile, interpolated linearly within its bin; NaN when empty. Weighted: of the
  /// weighted distribution, normalised by `normaliser` (default: the total mass).
  double Quantile(double q, double normaliser = 0.0) const;
  nlohmann::ordered_json ToJson() const;
};

/// Everything aggregated for one avoider over the encounters run. Every statistic takes a
/// weight per run (1 in a campaign; p/q in an importance-sampling stage): counts stay counts,
/// and the weighted sums beside them give the rates, means and percentiles under p.
struct AvoiderAggregate {
  std::string name;
  std::uint64_t runs = 0, collisions = 0, diverged = 0, errors = 0;
  std::uint64_t induced = 0, resolved = 0;  ///< vs `none` on the same encounter (if none flew)
  double min_rd_sum_m = 0.0;
  Histogram min_rd_m{-5.0, 0.05, 1000};            // −5 … 45 m in 5 cm bins
  std::uint64_t avoid_runs = 0;                   // runs that entered AVOID
  double overshoot_sum_mps = 0.0, overshoot_max_mps = -std::numeric_limits<double>::infinity();
  Histogram overshoot_mps{-1.5, 0.01, 700};       // −1.5 … 5.5 m/s in 1 cm/s bins
  double time_in_avoid_sum_s = 0.0;
  std::uint64_t interventions_sum = 0;
  Histogram solve_time_us{-2.0, 0.02, 400, true};  // 0.01 µs … 1e6 µs, 50 bins a decade (by run mean)
  double solve_time_max_us = 0.0;
  std::uint64_t solver_failures = 0, solver_stopped = 0;
  std::map<std::string, std::uint64_t> solver_statuses;  ///< summed over runs: merges exactly
  std::vector<std::uint64_t> collided_encounters;  ///< sparse: which encounters collided (for pairing)
  double simulated_s = 0.0;
  // Weighted sums (equal to the counts and sums above when every weight is 1).
  bool weighted = false;
  double weight_sum = 0.0, collision_weight = 0.0, min_rd_weighted_sum_m = 0.0, avoid_weight = 0.0,
         overshoot_weighted_sum_mps = 0.0;

  void Add(const EncounterRecord& r, double r_max_mps, double weight = 1.0);
};

/// One avoider's entry of a report. Weighted aggregates carry, beside the counts, "weighted":
/// the rates, means and percentiles under p, each run counting weight / runs.
nlohmann::ordered_json AvoiderAggregateJson(const AvoiderAggregate& a);

struct CampaignResult {
  std::vector<AvoiderAggregate> avoiders;
  std::uint64_t encounters_done = 0;
  double wall_time_s = 0.0;
  int threads = 1;
  std::uint64_t resumed_encounters = 0;  ///< taken from the journal
  bool interrupted = false;              ///< stopped early by RunOptions::cancel
};

struct RunOptions {
  int threads = 1;
  std::string journal;   ///< append finished blocks here (and read them with resume)
  bool resume = false;
  std::string records;   ///< write every EncounterRecord as JSON lines (atomically, at the end)
  std::uint64_t stop_after = 0;  ///< run at most this many encounters now (0: all); resume later
  /// Called after each block from the calling thread: encounters done, total.
  std::function<void(std::uint64_t, std::uint64_t)> progress;
  /// Called from the calling thread with what the journal's reader found worth telling.
  std::function<void(const std::string&)> warn;
  /// When set and it becomes true (e.g. from a signal handler), no new run starts, the block
  /// in flight is dropped, and RunCampaign returns what is done: the encounters covered are
  /// [first, first + encounters_done), every finished block is in the journal.
  const std::atomic<bool>* cancel = nullptr;
};

/// Flies every avoider through encounters [first, first + encounters). Blocks of block_size run
/// in parallel (OpenMP) and are reduced in encounter order, so results are identical for any
/// thread count. A throwing or diverging run is an outcome, never a crash. Throws
/// engine::InputError for a journal that is not this campaign's, OutputError for a journal or
/// records file that cannot be written (both before any run when they can be told then).
CampaignResult RunCampaign(const sampler::CampaignConfig& c, const RunOptions& options);

/// Runs one avoider on one encounter config (the unit of a campaign).
EncounterRecord RunEncounter(const engine::Config& encounter, std::uint64_t k, int avoider_index);

/// FNV-1a of the resolved campaign config: identifies a campaign in journals and reports.
std::string CampaignHash(const sampler::CampaignConfig& c);

/// The plugins that provide any of `avoiders`, in load order, as reports and journals record
/// them: [{"name", "path", "sha256", "avoiders"}]. Empty when every avoider is built in.
nlohmann::ordered_json PluginsJson(const std::vector<std::string>& avoiders);

/// A report number: null when not finite (JSON has no NaN or infinity).
nlohmann::ordered_json NumberOrNull(double v);

/// Encounter k of campaign c as a replayable scenario config: `description`, the
/// `encounter_model` record (campaign hash, seed, k, log p, x: where it came from, and what a
/// campaign's "x" takes back), then the engine sections; flown by `avoider` when one is named.
nlohmann::ordered_json EncounterConfigJson(const sampler::CampaignConfig& c, const sampler::Encounter& e, std::uint64_t k,
                                           const std::string& description, const std::string& avoider = {});

/// The report document ("schema": "saa.report", "version": 1). "complete" is false for a
/// partial run; "encounters_covered" [lo, hi) says which encounters it holds.
nlohmann::ordered_json CampaignReportJson(const sampler::CampaignConfig& c, const CampaignResult& r);

/// One row per avoider for a person.
std::string CampaignSummaryTable(const sampler::CampaignConfig& c, const CampaignResult& r);

}  // namespace saa::reports
