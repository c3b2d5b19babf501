#pragma once

// Flying a campaign: its blocks, of the whole campaign or of one shard, journaled as they
// finish, read back from the journal when resuming, and handed on in block order, so that
// whoever sums them (reports/campaign.h) gets the same sequence for any thread count,
// executor, interruption or resume.

#include <atomic>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "runner/executor.h"
#include "runner/journal.h"
#include "runner/ranges.h"
#include "runner/record.h"
#include "runner/versions.h"
#include "sampler/sampler.h"
#include "sampler/sweep.h"

namespace saa::runner {

struct FlyOptions {
  int threads = 1;
  std::string journal;  ///< append finished blocks here (and read them with resume)
  /// When set (and `journal` empty), finished blocks are kept here instead: a point's part of a
  /// sweep's journal, opened by its caller.
  BlockJournal* blocks = nullptr;
  bool resume = false;
  /// Resume a journal that holds another build's results (the run then names every build).
  bool allow_other_build = false;
  std::uint64_t stop_after = 0;  ///< fly at most this many encounters now (0: all); resume later
  Shard shard;                   ///< fly only this shard's blocks
  /// Called after each block from the calling thread: encounters done, total.
  std::function<void(std::uint64_t, std::uint64_t)> progress;
  /// Called from the calling thread with what the journal's reader found worth telling.
  std::function<void(const std::string&)> warn;
  /// When set and it becomes true (e.g. from a signal handler), no new run starts, the block
  /// in flight is dropped, and the campaign returns what is done; every finished block is in
  /// the journal.
  const std::atomic<bool>* cancel = nullptr;
  /// When set, flies the blocks (e.g. over MPI ranks); otherwise `threads` threads of this
  /// process do (a ThreadExecutor).
  Executor* executor = nullptr;
};

/// What a campaign's flight covered.
struct CampaignRun {
  Ranges covered;                        ///< the encounters handed on
  std::uint64_t encounters_done = 0;     ///< RangesCount(covered)
  std::uint64_t resumed_encounters = 0;  ///< of them, read from the journal
  Shard shard;                           ///< the part of the campaign asked for
  bool interrupted = false;              ///< stopped early by FlyOptions::cancel
  /// Every build whose results the run holds (this one last), when they are not all this one's.
  std::vector<Build> builds;
  int threads = 1;
  double wall_time_s = 0.0;
};

/// Receives one block's records (encounter-major, avoider-minor), in block order.
using BlockReducer = std::function<void(std::uint64_t block, const std::vector<EncounterRecord>& records)>;

/// Flies every avoider of c through the shard's encounters (from the journal where it has
/// them) and hands each block to `reduce` in block order. Throws engine::InputError for a
/// journal that is not this campaign's and OutputError for one that cannot be written, both
/// before any run.
CampaignRun FlyCampaign(const sampler::CampaignConfig& c, const FlyOptions& options, const BlockReducer& reduce);

/// What a command line (or a Python call) changes in a campaign config before it flies: each
/// field left at its default keeps the config's value.
struct CampaignOverrides {
  std::uint64_t encounters = 0;  ///< 0: the config's
  std::optional<std::uint64_t> first, seed;
  std::vector<std::string> avoiders;  ///< empty: the config's
  std::string perception;             ///< "lidar", "ground_truth" or empty: the config's
};

/// The campaign as it will fly: `c` (read from `source`, which messages name) with the
/// overrides applied, and every avoider registered and its section valid. Throws
/// engine::ConfigError before any work.
sampler::CampaignConfig ResolveCampaign(sampler::CampaignConfig c, const std::string& source, const CampaignOverrides& o);

/// A scenario config as it will fly: `c` (from `source`) flown by `avoider` and with
/// `perception` when they are not empty, its avoider section validated. Throws
/// engine::ConfigError before any work.
engine::Config ResolveScenario(engine::Config c, const std::string& source, const std::string& avoider,
                               const std::string& perception);

/// A sweep file's sweep as it will fly: every point's campaign resolved as ResolveCampaign
/// resolves a campaign (its avoiders registered, their sections valid). Throws
/// engine::ConfigError before any work, a bad point naming its axis, value and rule.
sampler::SweepConfig ResolveSweep(const nlohmann::json& j, const std::string& source);
sampler::SweepConfig LoadSweep(const std::string& path);

/// FNV-1a of what a sweep flies (every point's campaign hash, in order, and its axes):
/// identifies it in journals and reports.
std::string SweepHash(const sampler::SweepConfig& s);

/// The registered avoiders, comma-separated, for messages and help texts.
std::string AvoiderNamesText();

/// FNV-1a of the resolved campaign config: identifies a campaign in journals and reports.
std::string CampaignHash(const sampler::CampaignConfig& c);

/// The plugins that provide any of `avoiders`, in load order, as reports and journals record
/// them: [{"name", "path", "sha256", "avoiders"}]. Empty when every avoider is built in.
nlohmann::ordered_json PluginsJson(const std::vector<std::string>& avoiders);

}  // namespace saa::runner
