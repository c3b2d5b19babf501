#include "runner/campaign.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>

#include "avoiders/avoider.h"
#include "avoiders/plugins.h"
#include "runner/journal.h"

namespace saa::runner {

using json = nlohmann::ordered_json;

CampaignRun FlyCampaign(const sampler::CampaignConfig& c, const FlyOptions& options, const BlockReducer& reduce) {
  const auto start = std::chrono::steady_clock::now();
  const std::uint64_t n_blocks = CampaignBlocks(c);
  CampaignRun run;
  run.threads = std::max(1, options.threads);
  run.shard = options.shard;

  // The journal is opened before any work: a destination that cannot be written fails now.
  std::unique_ptr<CampaignJournal> own;
  BlockJournal* journal = options.blocks;
  if (!options.journal.empty()) {
    own = std::make_unique<CampaignJournal>(options.journal, c, n_blocks, options.resume, options.allow_other_build);
    run.builds = own->mixed_builds();
    if (options.warn) {
      for (const std::string& w : own->warnings()) options.warn(w);
    }
    journal = own.get();
  }
  const auto cancelled = [&] { return options.cancel && options.cancel->load(std::memory_order_relaxed); };

  const std::vector<std::uint64_t> blocks = ShardBlocks(options.shard, n_blocks);
  const std::uint64_t to_do = ShardEncounters(c, options.shard);
  // The blocks to fly now: the shard's, less the journaled ones, up to stop_after encounters.
  std::vector<std::uint64_t> to_fly;
  std::uint64_t planned = 0;
  for (const std::uint64_t b : blocks) {
    if (journal && journal->Has(b)) continue;
    if (options.stop_after > 0 && planned >= options.stop_after) break;
    to_fly.push_back(b);
    planned += BlockEncounters(c, b);
  }
  std::mutex journal_mutex;
  const BlockSink append = [&](std::uint64_t b, const std::vector<EncounterRecord>& flown) {
    if (!journal) return;
    const std::lock_guard<std::mutex> lock(journal_mutex);
    journal->Append(b, flown);
  };
  ThreadExecutor threads(run.threads, options.cancel);
  Executor& executor = options.executor ? *options.executor : threads;
  executor.Start(c, to_fly, append);
  std::size_t next_fly = 0;
  std::vector<EncounterRecord> block;
  for (const std::uint64_t b : blocks) {
    const std::uint64_t k0 = BlockFirst(c, b), count = BlockEncounters(c, b);
    if (journal && journal->Has(b)) {
      block = journal->Read(b);
      run.resumed_encounters += count;
    } else {
      if (next_fly == to_fly.size() || to_fly[next_fly] != b) break;  // stop_after reached
      ++next_fly;
      if (!executor.Next(b, block)) break;  // a stop: the block in flight is dropped
    }
    reduce(b, block);
    run.encounters_done += count;
    AddRange(run.covered, k0, k0 + count);
    if (options.progress) options.progress(run.encounters_done, to_do);
  }
  run.interrupted = cancelled() && run.encounters_done < to_do;  // a stop after the last block changes nothing
  run.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return run;
}

std::string AvoiderNamesText() {
  std::string names;
  for (const std::string& n : avoiders::AvoiderNames()) names += (names.empty() ? "" : ", ") + n;
  return names;
}

sampler::CampaignConfig ResolveCampaign(sampler::CampaignConfig c, const std::string& source, const CampaignOverrides& o) {
  if (o.encounters > sampler::kMaxEncounters) {
    throw engine::ConfigError("--encounters " + std::to_string(o.encounters) + ": must be <= " +
                              std::to_string(sampler::kMaxEncounters) + " (split larger campaigns with --first)");
  }
  if (o.encounters > 0) c.encounters = o.encounters;
  if (o.first) c.first = *o.first;
  if (o.seed) c.seed = *o.seed;
  if (c.first > std::numeric_limits<std::uint64_t>::max() - c.encounters) {
    throw engine::ConfigError("--first " + std::to_string(c.first) + ": first + encounters must not pass 2^64 - 1");
  }
  if (!o.avoiders.empty()) c.avoiders = o.avoiders;
  if (o.perception == "lidar") c.base.perception.mode = engine::PerceptionMode::kLidar;
  if (o.perception == "ground_truth") c.base.perception.mode = engine::PerceptionMode::kGroundTruth;
  if (!o.perception.empty() && o.perception != "lidar" && o.perception != "ground_truth") {
    throw engine::ConfigError("perception " + o.perception + ": must be lidar or ground_truth");
  }
  const std::vector<std::string> known = avoiders::AvoiderNames();
  for (const std::string& name : c.avoiders) {
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      throw engine::ConfigError(source + ": /campaign/avoiders: \"" + name + "\" is not an avoider; valid: " +
                                AvoiderNamesText() + " (a plugin's avoiders need --plugin LIB.so)");
    }
    engine::Config probe = c.base;
    probe.avoider.name = name;
    avoiders::ValidateAvoiderConfig(probe, source);
  }
  return c;
}

engine::Config ResolveScenario(engine::Config c, const std::string& source, const std::string& avoider,
                               const std::string& perception) {
  if (!avoider.empty()) c.avoider.name = avoider;
  if (perception == "lidar") c.perception.mode = engine::PerceptionMode::kLidar;
  if (perception == "ground_truth") c.perception.mode = engine::PerceptionMode::kGroundTruth;
  if (!perception.empty() && perception != "lidar" && perception != "ground_truth") {
    throw engine::ConfigError("perception " + perception + ": must be lidar or ground_truth");
  }
  avoiders::ValidateAvoiderConfig(c, avoider.empty() ? source : source + " with --avoider " + avoider);
  return c;
}

namespace {

std::string Fnv1a(const std::string& text) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char ch : text) h = (h ^ ch) * 1099511628211ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace

std::string CampaignHash(const sampler::CampaignConfig& c) {
  sampler::CampaignConfig identity = c;
  identity.encounters = 0;  // a journal may be resumed for the same campaign with any count
  return Fnv1a(sampler::CampaignToJson(identity).dump());
}

sampler::SweepConfig ResolveSweep(const nlohmann::json& j, const std::string& source) {
  return sampler::SweepFromJson(
      j, source,
      [](sampler::CampaignConfig& c, const std::string& point) { c = ResolveCampaign(std::move(c), point, CampaignOverrides{}); },
      avoiders::AvoiderDefaults());
}

sampler::SweepConfig LoadSweep(const std::string& path) { return ResolveSweep(engine::ReadConfigJson(path), path); }

std::string SweepHash(const sampler::SweepConfig& s) {
  json identity = json::array();
  for (const sampler::SweepPoint& p : s.points) identity.push_back(CampaignHash(p.campaign));
  json axes = json::array();
  for (const sampler::SweepAxis& a : s.axes) axes.push_back({a.name, a.pointer});
  return Fnv1a(json{{"points", identity}, {"axes", axes}}.dump());
}

json PluginsJson(const std::vector<std::string>& avoiders) {
  json out = json::array();
  for (const avoiders::PluginInfo& p : avoiders::LoadedPlugins()) {
    const bool used = std::any_of(p.avoiders.begin(), p.avoiders.end(), [&](const std::string& a) {
      return std::find(avoiders.begin(), avoiders.end(), a) != avoiders.end();
    });
    if (used) out.push_back({{"name", p.name}, {"path", p.path}, {"sha256", p.sha256}, {"avoiders", p.avoiders}});
  }
  return out;
}

}  // namespace saa::runner
