#pragma once

// saa estimate: a rare-event estimator (sampler/estimate.h) flying one avoider through the
// encounters of a campaign's model. Run r is encounter r: a standard point of the model (ce,
// ams) or the model's own draw (mc, the same encounters a campaign flies), with the sensor noise
// of (seed, r). Batches run in parallel through RunEncounter, so a throwing or diverging run is
// an outcome (counted, and scored as a failure), and the estimate is the same for any threads.

#include <atomic>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reports/campaign.h"
#include "reports/journal.h"
#include "sampler/estimate.h"
#include "sampler/sampler.h"

namespace saa::reports {

struct EncounterEstimate {
  sampler::Estimate estimate;
  std::vector<std::string> outcomes;  ///< each run's outcome ("ok", "diverged", "error"), by run index
  /// The runs that estimate p (mc: all; ce: the final stage, weighted by p/q), aggregated as a
  /// campaign aggregates an avoider; empty (no runs) for ams, whose particles are not draws of p.
  AvoiderAggregate aggregate;
  std::uint64_t diverged = 0, errors = 0;
  std::uint64_t journaled_runs = 0;  ///< runs read from the journal rather than flown
  double flown_simulated_s = 0.0;    ///< simulated time of the runs flown by this process's run
  int threads = 1;
  double wall_time_s = 0.0, simulated_s = 0.0;
};

/// The score of a run: ground-truth min R_d over objects and time; −∞ when the run diverged
/// or failed (a failure: never a silently dropped sample).
double RunScore(double min_rd_m, const std::string& outcome);

/// Runs tasks 0 … n − 1 of one batch and returns their results in index order. The estimator
/// flies batches on this process's threads by default; cluster/mpi.h's RunBatch spreads them
/// over MPI ranks, every rank running the same estimator on the same results. `known`, when
/// not empty, holds the batch's results already (read from the journal on rank 0): they are
/// handed to every rank instead of being flown.
using BatchRunner = std::function<std::vector<std::string>(std::uint64_t n, const std::function<std::string(std::uint64_t)>& task,
                                                           const std::vector<std::string>& known)>;

/// Thrown by EstimateCollisionRate when `cancel` was set: the batch in flight was dropped,
/// every batch before it is in the journal.
struct EstimateInterrupted : std::runtime_error {
  EstimateInterrupted() : std::runtime_error("the estimate was interrupted") {}
};

/// Where an estimate keeps its batches, and what stops it.
struct EstimateRunOptions {
  int threads = 1;
  BatchRunner runner;  ///< empty: this process's threads
  /// Batches are read from it when it has them, and appended to it when flown. Under MPI only
  /// rank 0 has one.
  EstimateJournal* journal = nullptr;
  /// Set (by a signal handler): stop before the next batch, dropping the one in flight (its
  /// remaining runs are skipped). Not read with a runner: every rank must take the same steps.
  const std::atomic<bool>* cancel = nullptr;
};

/// Runs the estimator for `avoider` (validated by the caller) on c's encounter model. Through
/// a runner or from a journal, batches give the same runs, scores and estimate. Throws
/// EstimateInterrupted when cancelled, engine::InputError for a journal that is not this
/// estimate's.
EncounterEstimate EstimateCollisionRate(const sampler::CampaignConfig& c, const std::string& avoider,
                                        const sampler::EstimateOptions& options, const EstimateRunOptions& run);

/// The estimate journal's header: the model (the campaign hash), the avoider and its plugin,
/// the perception and every estimator option, so that a journal resumes only its own estimate.
nlohmann::ordered_json EstimateJournalHeader(const sampler::CampaignConfig& c, const std::string& avoider,
                                             const sampler::EstimateOptions& options);

/// Throws std::exception unless `text` is run `run` of an estimate of `avoider` (as journaled).
void CheckEstimateRunText(const std::string& text, const std::string& avoider, std::uint64_t run);

/// The encounter of run `run` as the estimator flew it (a kept worst run, replayable).
sampler::Encounter EstimateRunEncounter(const sampler::CampaignConfig& c, const sampler::ScoredRun& run);

/// The report document ("schema": "saa.estimate", "version": 1).
nlohmann::ordered_json EstimateReportJson(const sampler::CampaignConfig& c, const std::string& avoider,
                                          const sampler::EstimateOptions& options, const EncounterEstimate& r);

}  // namespace saa::reports
