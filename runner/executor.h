#pragma once

// Where runs are flown. Every command that flies encounters (campaign, estimate, falsify)
// hands its work to an Executor as batches of runs; the executor flies them through FlyRuns,
// several at a time in lockstep, the one place where a run that throws or diverges becomes a
// recorded outcome (RunEncounter does the same for one encounter alone). This process's
// threads (ThreadExecutor) or MPI ranks (runner/mpi.h) fly the same batch to the same records,
// in index order, so no result depends on who flew what, nor on which runs flew together.

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "engine/config.h"
#include "engine/simulation.h"
#include "runner/record.h"
#include "sampler/sampler.h"

namespace saa::runner {

/// A batch of runs, numbered 0 … size − 1. An executor calls each function once per run, from
/// several threads at once (one at a time with one thread), and what they return must depend
/// on i alone.
struct Batch {
  std::uint64_t size = 0;
  /// Run i's encounter index and avoider index, as its record names them.
  std::function<std::pair<std::uint64_t, int>(std::uint64_t i)> id;
  /// Run i's encounter, with the avoider that flies it set; may throw (the run's outcome is
  /// then an error).
  std::function<engine::Config(std::uint64_t i)> make;
  /// When not null (on the process that coordinates): the batch's records, known already (a
  /// journaled batch). They are handed to every participant instead of being flown.
  const std::vector<EncounterRecord>* known = nullptr;
  /// The campaign's near-miss margin: a near miss gets a cause (runner/cause.h).
  double near_miss_m = sampler::kDefaultNearMissM;
};

/// Runs [lo, hi) of `batch` as a batch of their own (run i is the batch's run lo + i).
Batch Slice(const Batch& batch, std::uint64_t lo, std::uint64_t hi);

/// Flies one avoider through one encounter config (the unit of every batch): its metrics, or
/// a diverged outcome with the reason. Throws nothing: an exception is an error record. When
/// `stop` (if given) becomes true during the flight, the flight ends within a step and there is
/// no record (nullopt): a stopped run is flown again, whole, when the work resumes. A run that
/// counts as a collision or comes within `near_miss_m` gets its cause.
std::optional<EncounterRecord> RunEncounter(const engine::Config& encounter, std::uint64_t k, int avoider_index,
                                            const std::atomic<bool>* stop = nullptr,
                                            double near_miss_m = sampler::kDefaultNearMissM);

/// The record of a finished flight of `encounter` (RunEncounter's second half): its metrics,
/// its critical object and what the stack knew of it, and its cause when it needs one.
EncounterRecord RecordOf(const engine::Config& encounter, const engine::RunMetrics& m, std::uint64_t k, int avoider_index,
                         double near_miss_m);
/// The record of a run that raised an error: a failed run, its cause "solver".
EncounterRecord ErrorRecord(std::uint64_t k, int avoider_index, std::string reason, double near_miss_m);

/// Runs lo .. hi − 1 of `batch` (at most four) flown together in lockstep on this thread
/// (engine::FlyInLockstep), each record into records[i − lo]: each the record RunEncounter gives
/// that run alone, whatever flies beside it, however it ends (a run that throws, in building or
/// in flight, gets its error record and the others fly on). False if `stop` ended the flights.
bool FlyRuns(const Batch& batch, std::uint64_t lo, std::uint64_t hi, std::span<EncounterRecord> records,
             const std::atomic<bool>* stop = nullptr);

/// The runs of block `block` of campaign c, encounter-major and avoider-minor: run t is
/// encounter BlockFirst + t / n of avoider t % n, sampled from (seed, encounter).
Batch BlockBatch(const sampler::CampaignConfig& c, std::uint64_t block);

/// Receives a campaign block as soon as it is flown (from any thread, in any order): the
/// journal's sink.
using BlockSink = std::function<void(std::uint64_t block, const std::vector<EncounterRecord>& records)>;

class Executor {
 public:
  virtual ~Executor() = default;

  /// Flies every run of `batch`, returning the records in index order. Under MPI every rank
  /// calls it with the same batch and every rank receives every record. False when the run was
  /// cancelled before the batch was done: the batch is dropped.
  virtual bool Fly(const Batch& batch, std::vector<EncounterRecord>& records) = 0;

  /// Campaigns: called once, before any Next, with the blocks of c still to fly in the order
  /// they will be asked for. `journal` receives each as soon as it is flown; an executor may
  /// fly blocks ahead of the one asked for (spread over ranks).
  virtual void Start(const sampler::CampaignConfig& c, const std::vector<std::uint64_t>& blocks, BlockSink journal) = 0;
  /// The records of `block`, the next in Start's order, flown (and journaled) if need be;
  /// false when the campaign was cancelled first.
  virtual bool Next(std::uint64_t block, std::vector<EncounterRecord>& records) = 0;

  /// How this executor describes itself in messages ("2 thread(s)", "3 MPI rank(s)").
  virtual std::string Describe() const = 0;
  /// Threads per process.
  virtual int threads() const = 0;
};

/// This process's threads (OpenMP), one run per task, dynamically scheduled. With one thread
/// the runs are flown in order on the calling thread. When `cancel` becomes true (a signal),
/// no new run starts, the runs in flight stop within a simulation step, and the batch in
/// flight is dropped.
class ThreadExecutor final : public Executor {
 public:
  /// `lanes`: how many runs each thread flies together in lockstep (1–4; 0, the default:
  /// engine::LockstepWidth()). Records do not depend on it, nor on `threads`.
  explicit ThreadExecutor(int threads, const std::atomic<bool>* cancel = nullptr, int lanes = 0);
  bool Fly(const Batch& batch, std::vector<EncounterRecord>& records) override;
  void Start(const sampler::CampaignConfig& c, const std::vector<std::uint64_t>& blocks, BlockSink journal) override;
  bool Next(std::uint64_t block, std::vector<EncounterRecord>& records) override;
  std::string Describe() const override;
  int threads() const override { return threads_; }

 private:
  bool cancelled() const { return cancel_ && cancel_->load(std::memory_order_relaxed); }

  int threads_;
  int lanes_;
  const std::atomic<bool>* cancel_;
  const sampler::CampaignConfig* campaign_ = nullptr;
  BlockSink journal_;
};

}  // namespace saa::runner
