#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reports/statistics.h"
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
  /// Adds another histogram's counts (and masses); throws std::invalid_argument unless it has
  /// the same bins.
  void Merge(const Histogram& other);
  /// From ToJson()'s object, which must have `like`'s bins; throws std::runtime_error naming
  /// what is wrong.
  static Histogram FromJson(const nlohmann::json& j, const Histogram& like);
};

/// Everything aggregated for one avoider over the encounters run. Every statistic takes a
/// weight per run (1 in a campaign; p/q in an importance-sampling stage): counts stay counts,
/// and the weighted sums beside them give the rates, means and percentiles under p. Every part
/// merges exactly (integer counts, exact sums, maxima, sorted lists), so aggregates of disjoint
/// encounter sets merge into the aggregate of their union, whatever the order.
struct AvoiderAggregate {
  std::string name;
  std::uint64_t runs = 0, collisions = 0, diverged = 0, errors = 0;
  std::uint64_t induced = 0, resolved = 0;  ///< vs `none` on the same encounter (if none flew)
  ExactSum min_rd_sum_m;
  Histogram min_rd_m{-5.0, 0.05, 1000};            // −5 … 45 m in 5 cm bins
  std::uint64_t avoid_runs = 0;                   // runs that entered AVOID
  ExactSum overshoot_sum_mps;
  double overshoot_max_mps = -std::numeric_limits<double>::infinity();
  Histogram overshoot_mps{-1.5, 0.01, 700};       // −1.5 … 5.5 m/s in 1 cm/s bins
  ExactSum time_in_avoid_sum_s;
  std::uint64_t interventions_sum = 0;
  Histogram solve_time_us{-2.0, 0.02, 400, true};  // 0.01 µs … 1e6 µs, 50 bins a decade (by run mean)
  double solve_time_max_us = 0.0;
  std::uint64_t solver_failures = 0, solver_stopped = 0;
  std::map<std::string, std::uint64_t> solver_statuses;  ///< summed over runs: merges exactly
  std::vector<std::uint64_t> collided_encounters;  ///< sparse: which encounters collided (for pairing)
  ExactSum simulated_s;
  // Weighted sums (equal to the counts and sums above when every weight is 1).
  bool weighted = false;
  ExactSum weight_sum, collision_weight, min_rd_weighted_sum_m, avoid_weight, overshoot_weighted_sum_mps;

  void Add(const EncounterRecord& r, double r_max_mps, double weight = 1.0);
  /// Adds the aggregate of a disjoint set of encounters of the same campaign.
  void Merge(const AvoiderAggregate& other);
};

/// One avoider's entry of a report. Weighted aggregates carry, beside the counts, "weighted":
/// the rates, means and percentiles under p, each run counting weight / runs. "sums" and the
/// histograms carry what a merge needs to rebuild the aggregate exactly.
nlohmann::ordered_json AvoiderAggregateJson(const AvoiderAggregate& a);
/// The aggregate behind an unweighted report entry (AvoiderAggregateJson's output); throws
/// std::runtime_error "POINTER: reason" for an entry that does not carry it.
AvoiderAggregate AvoiderAggregateFromJson(const nlohmann::json& entry, const std::string& name);

/// Encounter ranges [lo, hi), sorted and coalesced.
using Ranges = std::vector<std::pair<std::uint64_t, std::uint64_t>>;
void AddRange(Ranges& ranges, std::uint64_t lo, std::uint64_t hi);
std::uint64_t RangesCount(const Ranges& ranges);

/// Which blocks of a campaign one process runs: shard `index` of `count`, either every
/// count-th block from `index` (interleaved: shards of equal cost) or one contiguous run of
/// blocks. {0, 1} is the whole campaign.
struct Shard {
  std::uint64_t index = 0, count = 1;
  bool contiguous = false;
  bool whole() const { return count == 1; }
  bool operator==(const Shard&) const = default;
};
inline constexpr std::uint64_t kMaxShards = 1'000'000;
/// The blocks of a campaign of n_blocks blocks that shard s runs, in increasing order.
std::vector<std::uint64_t> ShardBlocks(const Shard& s, std::uint64_t n_blocks);
/// The number of blocks of a campaign, and the encounters of its shard s.
std::uint64_t CampaignBlocks(const sampler::CampaignConfig& c);
std::uint64_t ShardEncounters(const sampler::CampaignConfig& c, const Shard& s);
/// "I/N" with an optional ":contiguous" or ":interleaved"; throws engine::ConfigError.
Shard ParseShard(const std::string& text);
std::string ShardName(const Shard& s);

struct CampaignResult {
  std::vector<AvoiderAggregate> avoiders;
  std::uint64_t encounters_done = 0;  ///< encounters reduced: RangesCount(covered)
  Ranges covered;                     ///< which encounters the result holds
  Shard shard;                        ///< the part of the campaign this run was asked for
  double wall_time_s = 0.0;
  int threads = 1;
  std::uint64_t resumed_encounters = 0;  ///< taken from the journal
  bool interrupted = false;              ///< stopped early by RunOptions::cancel
};

/// Flies one block of a campaign here, OpenMP threads over its (encounter, avoider) runs: the
/// unit every executor hands out. Its records are in encounter-major, avoider-minor order. When
/// `cancel` becomes true the block is abandoned and false is returned.
bool FlyBlock(const sampler::CampaignConfig& c, std::uint64_t block, int threads, const std::atomic<bool>* cancel,
              std::vector<EncounterRecord>& records);

/// Where the blocks a campaign has still to fly are flown: in this process by default, or
/// spread over a cluster (cluster/mpi.h). The runner still reduces every block in block order,
/// so the report does not depend on who flew what.
class BlockExecutor {
 public:
  virtual ~BlockExecutor() = default;
  /// Called once, before any Next, with the blocks to fly in the order they will be asked for,
  /// and a sink that journals a finished block (thread-safe; call it as soon as a block is done,
  /// in any order: the journal does not care about order, and a kill then loses only what is
  /// in flight).
  virtual void Start(const std::vector<std::uint64_t>& blocks,
                     std::function<void(std::uint64_t, const std::vector<EncounterRecord>&)> journal) = 0;
  /// The records of `block`, the next in Start's order, waiting for it if need be; false when
  /// the campaign was cancelled first.
  virtual bool Next(std::uint64_t block, std::vector<EncounterRecord>& records) = 0;
  /// How this executor describes itself in messages ("2 MPI rank(s)").
  virtual std::string Describe() const = 0;
};

struct RunOptions {
  int threads = 1;
  std::string journal;   ///< append finished blocks here (and read them with resume)
  bool resume = false;
  std::string records;   ///< write every EncounterRecord as JSON lines (atomically, at the end)
  std::uint64_t stop_after = 0;  ///< run at most this many encounters now (0: all); resume later
  Shard shard;                   ///< run only this shard's blocks
  /// Called after each block from the calling thread: encounters done, total.
  std::function<void(std::uint64_t, std::uint64_t)> progress;
  /// Called from the calling thread with what the journal's reader found worth telling.
  std::function<void(const std::string&)> warn;
  /// When set and it becomes true (e.g. from a signal handler), no new run starts, the block
  /// in flight is dropped, and RunCampaign returns what is done (CampaignResult::covered);
  /// every finished block is in the journal.
  const std::atomic<bool>* cancel = nullptr;
  /// When set, flies the blocks (e.g. over MPI ranks) instead of this process's threads.
  BlockExecutor* executor = nullptr;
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
/// partial run or a shard; "covered_ranges" lists the encounter ranges it holds (and
/// "encounters_covered" is the one range [lo, hi), or null when there are several).
nlohmann::ordered_json CampaignReportJson(const sampler::CampaignConfig& c, const CampaignResult& r);

/// The report's "avoiders" object: each aggregate's entry, with the comparison against `none`
/// (risk ratio, induced and resolved collisions, McNemar) when none flew.
nlohmann::ordered_json AvoidersReportJson(const std::vector<AvoiderAggregate>& aggregates);

/// One row per avoider for a person.
std::string CampaignSummaryTable(const sampler::CampaignConfig& c, const CampaignResult& r);
std::string CampaignSummaryTable(const nlohmann::ordered_json& report);

}  // namespace saa::reports
