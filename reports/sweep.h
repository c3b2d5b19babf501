#pragma once

// A sweep's report: every point flown as a campaign (reports/campaign.h) on the same
// encounters, each point's metrics per avoider, the paired comparison of neighbouring points,
// the Pareto front of a chosen pair of metrics, and merging the parts of a sharded sweep.

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "reports/campaign.h"
#include "reports/estimate.h"
#include "runner/campaign.h"
#include "sampler/sweep.h"

namespace saa::reports {

struct SweepOptions {
  /// How every point flies: threads, shard, cancel, progress (over the whole sweep), executor;
  /// `journal` is the sweep's journal (one file for every point) and `blocks` is unused.
  runner::FlyOptions fly;
  /// Called on this process before and after each point flies (MPI: rank 0 greets the workers
  /// for the point, then stops them).
  std::function<void(std::size_t point, const sampler::CampaignConfig&c)> before_point, after_point;
  /// When set: every record, point by point, each point's in the records file's order.
  std::function<void(std::size_t point, const runner::EncounterRecord& r)> keep;
};

struct SweepResult {
  std::vector<CampaignResult> points;  ///< one per point of the design (empty for a point not reached)
  bool interrupted = false;
  double wall_time_s = 0.0;
  int threads = 1;
  runner::Shard shard;
  std::vector<runner::Build> builds;  ///< when the journal holds other builds' results
  std::uint64_t resumed_blocks = 0;   ///< blocks read from the journal
};

/// Flies every point of the sweep, one after another, each as a campaign on the same
/// encounters (runner::FlyCampaign), journaling every point's blocks in the one journal. A
/// stop ends the point in flight and starts no other; every finished block is journaled.
/// Throws engine::InputError for a journal that is not this sweep's, OutputError for one that
/// cannot be written, both before any run.
SweepResult RunSweep(const sampler::SweepConfig& s, const SweepOptions& options);

/// The sweep document ("schema": "saa.sweep", "version": 1) of a run.
nlohmann::ordered_json SweepReportJson(const sampler::SweepConfig& s, const SweepResult& r);

/// Flies every point through the estimator instead of a campaign (saa sweep --estimate): for
/// each point, each avoider's collision probability per encounter under the point's encounter
/// model, by `options.method`, with the estimator's runs, seed and stopping rule. Every rank of
/// an MPI job runs it alike (`run.executor`). Throws EstimateInterrupted when cancelled.
struct SweepEstimates {
  std::vector<std::vector<EncounterEstimate>> points;  ///< per point, per avoider (the sweep's order)
  double wall_time_s = 0.0;
  int threads = 1;
};
SweepEstimates EstimateSweep(const sampler::SweepConfig& s, const sampler::EstimateOptions& options,
                             const EstimateRunOptions& run,
                             const std::function<void(std::size_t point, const std::string& avoider)>& starting = {});

/// The sweep document of an estimate sweep: each point's estimates (saa.estimate documents) in
/// place of its campaign report, and its metrics from them.
nlohmann::ordered_json SweepEstimateReportJson(const sampler::SweepConfig& s, const sampler::EstimateOptions& options,
                                               const SweepEstimates& r);

/// The indices of the points of `xy` (x, y: both minimised) that no other point dominates (no
/// worse in both and better in one), in increasing x; points with a non-finite coordinate
/// take no part. Equal points are all kept.
std::vector<std::size_t> ParetoFront(const std::vector<std::pair<double, double>>& xy);

/// Merges sweep parts (the reports of its shards): each point's campaign reports merge as
/// saa merge merges a campaign's (reports/merge.h), and the document is built again from them.
/// Throws engine::InputError, naming the file and why, when a part is not a part of the same
/// sweep or a point's parts do not merge.
nlohmann::ordered_json MergeSweeps(const std::vector<std::string>& paths, bool allow_partial);

/// Is this document a sweep's? (saa merge and saa report tell the kinds apart by it.)
bool IsSweepDocument(const nlohmann::json& j);

/// One row per point and avoider for a person, the Pareto front marked.
std::string SweepSummaryTable(const nlohmann::ordered_json& doc);

}  // namespace saa::reports
