#pragma once

// Campaigns over MPI ranks (`mpirun -n K saa campaign ...`). Rank 0 coordinates and flies
// blocks too; every other rank is a worker that asks rank 0 for one block at a time, flies it
// with its OpenMP threads and sends its records back: dynamic load balancing at block
// granularity, with one request in flight per worker. Rank 0 journals each block as it
// arrives and reduces them in block order through the ordinary runner (reports/campaign.h), so
// the report is the single-process report, for any number of ranks and threads. Only rank 0
// opens files.
//
// Messages (MPI_COMM_WORLD, rank 0 <-> worker): the worker's hello (its identity: tool version,
// campaign hash, encounter range, plugins), then requests and results (a result is a journal
// line, and asks for the next block); rank 0 answers with a block to fly, or stop. A rank that
// dies ends the job: mpirun terminates the others, rank 0's journal keeps every block it
// received, and --resume (with any number of ranks) continues from there.

#include <atomic>
#include <memory>
#include <string>

#include "reports/campaign.h"
#include "sampler/sampler.h"

namespace saa::cluster {

/// MPI for the life of the process: MPI_Init_thread (serialized: rank 0 talks to the workers
/// from one communication thread) and MPI_Finalize, unless the session is abandoned (after a
/// failure or a signal, when ranks may be gone and finalizing could wait for them forever).
class Session {
 public:
  Session();
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  int rank() const { return rank_; }
  int size() const { return size_; }
  void Abandon() { abandoned_ = true; }

 private:
  int rank_ = 0, size_ = 1;
  bool abandoned_ = false;
};

/// Who a rank is, for the hello: ranks of one job must fly the same campaign with the same code.
std::string Identity(const sampler::CampaignConfig& c);

/// Rank 0's executor. Construction waits for every worker's hello and throws
/// engine::InputError when one runs another campaign (it is then told to stop).
class Coordinator final : public reports::BlockExecutor {
 public:
  Coordinator(Session& session, const sampler::CampaignConfig& c, int threads, const std::atomic<bool>* cancel);
  ~Coordinator() override;
  void Start(const std::vector<std::uint64_t>& blocks,
             std::function<void(std::uint64_t, const std::vector<reports::EncounterRecord>&)> journal) override;
  bool Next(std::uint64_t block, std::vector<reports::EncounterRecord>& records) override;
  std::string Describe() const override;
  /// After the runner returns: tells the workers to stop and waits for them (cancelled: does
  /// not wait, and abandons the session). Returns the blocks each rank flew, by rank.
  std::vector<std::uint64_t> Finish(bool cancelled);
  /// Mean time rank 0 spent handling a worker's result and answering it, per block (µs).
  double overhead_per_block_us() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

/// One batch of independent tasks spread over every rank (SPMD: every rank calls it with the
/// same n and the same tasks, as every rank of `saa estimate` runs the same estimator). Rank 0
/// hands out chunks of tasks to whichever rank asks, flies chunks itself, and broadcasts every
/// result; each rank returns all n results in index order. Chunks run on `threads` threads.
/// `known`, on rank 0, may hold the batch's results already (a journaled batch): nothing is
/// flown, and every rank returns them.
std::vector<std::string> RunBatch(Session& session, int threads, std::uint64_t n,
                                  const std::function<std::string(std::uint64_t)>& task,
                                  const std::vector<std::string>& known = {});

/// A worker rank: flies the blocks rank 0 assigns until it says stop. Returns 0 when told to
/// stop, 2 when rank 0 refused this rank (the reason printed), -1 when `cancel` stopped it.
int RunWorker(Session& session, const sampler::CampaignConfig& c, int threads, const std::atomic<bool>* cancel);

}  // namespace saa::cluster
