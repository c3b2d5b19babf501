#pragma once

// saa estimate: a rare-event estimator (sampler/estimate.h) flying one avoider through the
// encounters of a campaign's model. Run r is encounter r: a standard point of the model (ce,
// ams) or the model's own draw (mc, the same encounters a campaign flies), with the sensor noise
// of (seed, r). Batches run in parallel through RunEncounter, so a throwing or diverging run is
// an outcome (counted, and scored as a failure), and the estimate is the same for any threads.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "reports/campaign.h"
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
  int threads = 1;
  double wall_time_s = 0.0, simulated_s = 0.0;
};

/// The score of a run: ground-truth min R_d over objects and time; −∞ when the run diverged
/// or failed (a failure: never a silently dropped sample).
double RunScore(double min_rd_m, const std::string& outcome);

/// Runs tasks 0 … n − 1 of one batch and returns their results in index order. The estimator
/// flies batches on this process's threads by default; cluster/mpi.h's RunBatch spreads them
/// over MPI ranks, every rank running the same estimator on the same results.
using BatchRunner =
    std::function<std::vector<std::string>(std::uint64_t n, const std::function<std::string(std::uint64_t)>& task)>;

/// Runs the estimator for `avoider` (validated by the caller) on c's encounter model; with
/// `runner`, its batches fly through it (the same runs, scores and estimate).
EncounterEstimate EstimateCollisionRate(const sampler::CampaignConfig& c, const std::string& avoider,
                                        const sampler::EstimateOptions& options, int threads, const BatchRunner& runner = {});

/// The encounter of run `run` as the estimator flew it (a kept worst run, replayable).
sampler::Encounter EstimateRunEncounter(const sampler::CampaignConfig& c, const sampler::ScoredRun& run);

/// The report document ("schema": "saa.estimate", "version": 1).
nlohmann::ordered_json EstimateReportJson(const sampler::CampaignConfig& c, const std::string& avoider,
                                          const sampler::EstimateOptions& options, const EncounterEstimate& r);

}  // namespace saa::reports
