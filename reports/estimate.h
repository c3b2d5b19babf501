#pragma once

// saa estimate: a rare-event estimator (sampler/estimate.h) flying one avoider through the
// encounters of a campaign's model. Run r is encounter r: a standard point of the model (ce,
// ams) or the model's own draw (mc, the same encounters a campaign flies), with the sensor noise
// of (seed, r). Each batch the estimator asks for is flown by a runner::Executor, so a throwing
// or diverging run is an outcome (counted, and scored as a failure), and the estimate is the
// same for any threads and ranks.

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "reports/aggregate.h"
#include "runner/executor.h"
#include "runner/journal.h"
#include "runner/record.h"
#include "sampler/estimate.h"
#include "sampler/sampler.h"

namespace saa::reports {

struct EncounterEstimate {
  sampler::Estimate estimate;
  std::vector<runner::Outcome> outcomes;  ///< each run's outcome, by run index
  /// The runs that estimate p (mc: all; ce: the final stage, weighted by p/q), aggregated as a
  /// campaign aggregates an avoider; empty (no runs) for ams, whose particles are not draws of p.
  AvoiderAggregate aggregate;
  std::uint64_t diverged = 0, errors = 0;
  std::uint64_t journaled_runs = 0;  ///< runs read from the journal rather than flown
  double flown_simulated_s = 0.0;    ///< simulated time of the runs flown by this process's run
  int threads = 1;
  double wall_time_s = 0.0, simulated_s = 0.0;
  /// Every build whose runs the estimate holds (this one last), when its journal holds another's.
  std::vector<runner::Build> builds;
};

/// The score of a run: ground-truth min R_d over objects and time; −∞ when the run diverged
/// or failed (a failure: never a silently dropped sample).
double RunScore(double min_rd_m, runner::Outcome outcome);

/// Thrown by EstimateCollisionRate when `cancel` was set: the batch in flight was dropped,
/// every batch before it is in the journal.
struct EstimateInterrupted : std::runtime_error {
  EstimateInterrupted() : std::runtime_error("the estimate was interrupted") {}
};

/// Where an estimate flies its batches and keeps them, and what stops it.
struct EstimateRunOptions {
  int threads = 1;
  /// Flies every batch (every MPI rank then runs the same estimator on the same records);
  /// null: `threads` threads of this process.
  runner::Executor* executor = nullptr;
  /// Batches are read from it when it has them, and appended to it when flown. Under MPI only
  /// rank 0 has one.
  runner::EstimateJournal* journal = nullptr;
  /// Set (by a signal handler): stop before the next batch, dropping the one in flight (its
  /// remaining runs are skipped). Read by this process's threads, not by an executor given.
  const std::atomic<bool>* cancel = nullptr;
};

/// Checks what a caller chose apart from the model: one avoider, and each estimator option within
/// its range (the relative error in [1e-6, 10], at least 10 runs per cross-entropy stage, fewer
/// particles killed per level than there are, …). Throws engine::ConfigError naming the option
/// as the command line spells it.
void CheckEstimateOptions(const std::string& avoider, const sampler::EstimateOptions& options);

/// The estimate's journal at `path`, read whole and every line checked, before any run; what
/// its reader found worth telling goes to `warn`.
std::unique_ptr<runner::EstimateJournal> OpenEstimateJournal(const std::string& path, const sampler::CampaignConfig& c,
                                                             const std::string& avoider, const sampler::EstimateOptions& options,
                                                             bool resume, bool allow_other_build,
                                                             const std::function<void(const std::string&)>& warn);

/// Runs the estimator for `avoider` (validated by the caller) on c's encounter model. Through
/// any executor or from a journal, batches give the same runs, scores and estimate. Throws
/// EstimateInterrupted when cancelled, engine::InputError for a journal that is not this
/// estimate's.
EncounterEstimate EstimateCollisionRate(const sampler::CampaignConfig& c, const std::string& avoider,
                                        const sampler::EstimateOptions& options, const EstimateRunOptions& run);

/// The estimate journal's header: the model (the campaign hash), the avoider and its plugin,
/// the perception and every estimator option, so that a journal resumes only its own estimate,
/// and this build (which the journal checks apart: runner/journal.h).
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
