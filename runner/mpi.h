#pragma once

// MPI ranks as an executor (`mpirun -n K saa campaign|estimate ...`), built when CMake finds
// MPI. Only rank 0 opens files.
//
// Batches (estimates, SPMD): every rank runs the same estimator and calls Fly with the same
// batch. Rank 0 hands out chunks of runs to whichever rank asks, flies chunks itself, and
// broadcasts every record, so every rank takes the same next step.
//
// Campaigns: rank 0 coordinates and flies blocks too; every other rank serves, asking rank 0
// for one block at a time, flying it with its threads and sending its records back: dynamic
// load balancing at block granularity, with one request in flight per worker. Rank 0 journals
// each block as it arrives and hands blocks on in block order, so the report is the
// single-process report for any number of ranks and threads.
//
// Messages (MPI_COMM_WORLD, rank 0 <-> worker): a campaign worker's hello (its identity: tool
// version, campaign hash, encounter range, plugins), then requests and results (a result is a
// journal line, and asks for the next block); rank 0 answers with a block to fly, or stop. A
// rank that dies ends the job: mpirun terminates the others, rank 0's journal keeps every block
// it received, and --resume (with any number of ranks) continues from there.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "runner/executor.h"
#include "sampler/sampler.h"

namespace saa::runner {

/// MPI for the life of the process: MPI_Init_thread (serialized: rank 0 talks to the workers
/// from one communication thread) and MPI_Finalize, unless the session is abandoned (after a
/// failure or a signal, when ranks may be gone and finalizing could wait for them forever).
class MpiSession {
 public:
  MpiSession();
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  void Abandon() { abandoned_ = true; }

 private:
  int rank_ = 0, size_ = 1;
  bool abandoned_ = false;
};

/// Who a rank is, for the hello: ranks of one job must fly the same campaign with the same code.
std::string MpiIdentity(const sampler::CampaignConfig& c);

/// Every rank's executor; each flies with `threads` threads.
class MpiExecutor final : public Executor {
 public:
  MpiExecutor(MpiSession& session, int threads, const std::atomic<bool>* cancel);
  ~MpiExecutor() override;

  /// Batches, on every rank (cancel is not read: every rank must take the same steps).
  bool Fly(const Batch& batch, std::vector<EncounterRecord>& records) override;

  /// Rank 0, before a campaign: waits for every worker's hello and throws engine::InputError
  /// when one runs another campaign (every worker is then told to stop).
  void Greet(const sampler::CampaignConfig& c);
  /// Rank 0: the campaign's blocks, flown here and by the workers. Campaigns may follow one
  /// another (a sweep's points): each is greeted, started and finished in turn, and each
  /// worker serves each in the same order.
  void Start(const sampler::CampaignConfig& c, const std::vector<std::uint64_t>& blocks, BlockSink journal) override;
  bool Next(std::uint64_t block, std::vector<EncounterRecord>& records) override;
  /// Rank 0, after the campaign: tells the workers to stop and waits for them (cancelled: does
  /// not wait, and abandons the session). Returns the blocks each rank flew, by rank.
  std::vector<std::uint64_t> Finish(bool cancelled);
  /// Mean time rank 0 spent handling a worker's result and answering it, per block (µs).
  double overhead_per_block_us() const;

  /// A worker rank's campaign: flies the blocks rank 0 assigns until it says stop. Returns 0
  /// when told to stop, 2 when rank 0 refused this rank (the reason printed), -1 when `cancel`
  /// stopped it.
  int Serve(const sampler::CampaignConfig& c);

  std::string Describe() const override;
  int threads() const override;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace saa::runner
