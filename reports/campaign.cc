#include "reports/campaign.h"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include "avoiders/avoider.h"
#include "avoiders/plugins.h"
#include "engine/simulation.h"
#include "reports/journal.h"
#include "reports/output_file.h"
#include "reports/replay.h"
#include "reports/statistics.h"
#include "reports/versions.h"

namespace saa::reports {

using json = nlohmann::ordered_json;

json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

namespace {
double NumberOrNan(const nlohmann::json& j) {
  return j.is_number() ? j.get<double>() : std::numeric_limits<double>::quiet_NaN();
}
bool SameDouble(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }
}  // namespace

bool EncounterRecord::operator==(const EncounterRecord& o) const {
  return encounter == o.encounter && avoider == o.avoider && outcome == o.outcome && reason == o.reason &&
         collision == o.collision && SameDouble(min_rd_m, o.min_rd_m) && SameDouble(first_collision_s, o.first_collision_s) &&
         SameDouble(max_speed_in_avoid_mps, o.max_speed_in_avoid_mps) && time_in_avoid_s == o.time_in_avoid_s &&
         time_in_coast_s == o.time_in_coast_s && interventions == o.interventions && mode_changes == o.mode_changes &&
         SameDouble(first_trigger_s, o.first_trigger_s) && solves == o.solves && solver_failures == o.solver_failures &&
         solver_stopped == o.solver_stopped && solver_statuses == o.solver_statuses && simulated_s == o.simulated_s;
  // Solve times are wall-clock measurements: deliberately not part of equality.
}

json RecordToJson(const EncounterRecord& r, const std::vector<std::string>& avoiders) {
  return {{"encounter", r.encounter},
          {"avoider", avoiders.at(static_cast<std::size_t>(r.avoider))},
          {"outcome", r.outcome},
          {"reason", r.reason},
          {"collision", r.collision},
          {"min_rd_m", NumberOrNull(r.min_rd_m)},
          {"first_collision_s", NumberOrNull(r.first_collision_s)},
          {"max_speed_in_avoid_mps", NumberOrNull(r.max_speed_in_avoid_mps)},
          {"time_in_avoid_s", r.time_in_avoid_s},
          {"time_in_coast_s", r.time_in_coast_s},
          {"interventions", r.interventions},
          {"mode_changes", r.mode_changes},
          {"first_trigger_s", NumberOrNull(r.first_trigger_s)},
          {"solves", r.solves},
          {"solver_failures", r.solver_failures},
          {"solver_stopped", r.solver_stopped},
          {"solver_statuses", SolverStatusesJson(r.solver_statuses)},
          {"solve_time_mean_us", r.solve_time_mean_us},
          {"solve_time_max_us", r.solve_time_max_us},
          {"simulated_s", r.simulated_s}};
}

EncounterRecord RecordFromJson(const nlohmann::json& j, const std::vector<std::string>& avoiders) {
  EncounterRecord r;
  if (!j.at("encounter").is_number_unsigned()) throw std::runtime_error("\"encounter\" must be an integer >= 0");
  r.encounter = j.at("encounter").get<std::uint64_t>();
  const auto it = std::find(avoiders.begin(), avoiders.end(), j.at("avoider").get<std::string>());
  if (it == avoiders.end()) throw std::runtime_error("record names an avoider not in the campaign");
  r.avoider = static_cast<int>(it - avoiders.begin());
  r.outcome = j.at("outcome").get<std::string>();
  r.reason = j.at("reason").get<std::string>();
  r.collision = j.at("collision").get<bool>();
  r.min_rd_m = NumberOrNan(j.at("min_rd_m"));
  r.first_collision_s = NumberOrNan(j.at("first_collision_s"));
  r.max_speed_in_avoid_mps = NumberOrNan(j.at("max_speed_in_avoid_mps"));
  r.time_in_avoid_s = j.at("time_in_avoid_s").get<double>();
  r.time_in_coast_s = j.at("time_in_coast_s").get<double>();
  r.interventions = j.at("interventions").get<std::int64_t>();
  r.mode_changes = j.at("mode_changes").get<std::int64_t>();
  r.first_trigger_s = NumberOrNan(j.at("first_trigger_s"));
  r.solves = j.at("solves").get<std::int64_t>();
  r.solver_failures = j.at("solver_failures").get<std::int64_t>();
  r.solver_stopped = j.at("solver_stopped").get<std::int64_t>();
  for (const auto& [name, count] : j.at("solver_statuses").items()) r.solver_statuses.emplace_back(name, count.get<std::int64_t>());
  r.solve_time_mean_us = j.at("solve_time_mean_us").get<double>();
  r.solve_time_max_us = j.at("solve_time_max_us").get<double>();
  r.simulated_s = j.at("simulated_s").get<double>();
  return r;
}

void Histogram::Add(double x, double weight) {
  if (std::isnan(x)) return;
  if (weight != 1.0 && !weighted) {
    weighted = true;  // the mass so far is the count so far
    mass.assign(counts.begin(), counts.end());
    underflow_mass = static_cast<double>(underflow), overflow_mass = static_cast<double>(overflow);
  }
  if (log10) x = x > 0.0 ? std::log10(x) : -std::numeric_limits<double>::infinity();
  const double pos = (x - lo) / width;
  if (pos < 0.0) {
    ++underflow;
    if (weighted) underflow_mass += weight;
  } else if (pos >= static_cast<double>(counts.size())) {
    ++overflow;
    if (weighted) overflow_mass += weight;
  } else {
    ++counts[static_cast<std::size_t>(pos)];
    if (weighted) mass[static_cast<std::size_t>(pos)] += weight;
  }
}

std::int64_t Histogram::total() const {
  std::int64_t n = underflow + overflow;
  for (std::int64_t c : counts) n += c;
  return n;
}

double Histogram::total_mass() const {
  if (!weighted) return static_cast<double>(total());
  double m = underflow_mass + overflow_mass;
  for (double v : mass) m += v;
  return m;
}

double Histogram::Quantile(double q, double normaliser) const {
  const double n = normaliser > 0.0 ? normaliser : total_mass();
  if (!(n > 0.0) || total() == 0) return std::numeric_limits<double>::quiet_NaN();
  const double target = q * n;
  double seen = weighted ? underflow_mass : static_cast<double>(underflow);
  const auto unlog = [&](double v) { return log10 ? std::pow(10.0, v) : v; };
  if (target <= seen) return unlog(lo);
  for (std::size_t i = 0; i < counts.size(); ++i) {
    const double c = weighted ? mass[i] : static_cast<double>(counts[i]);
    if (c > 0 && seen + c >= target) return unlog(lo + width * (static_cast<double>(i) + (target - seen) / c));
    seen += c;
  }
  if (normaliser > 0.0 && seen + (weighted ? overflow_mass : static_cast<double>(overflow)) < target) {
    return std::numeric_limits<double>::quiet_NaN();  // the weights never reach q of the normaliser
  }
  return unlog(lo + width * static_cast<double>(counts.size()));
}

json Histogram::ToJson() const {
  json j = {{"lo", lo}, {"width", width}, {"log10", log10}, {"counts", counts}, {"underflow", underflow}, {"overflow", overflow}};
  if (weighted) j["mass"] = mass, j["underflow_mass"] = underflow_mass, j["overflow_mass"] = overflow_mass;
  return j;
}

void Histogram::Merge(const Histogram& o) {
  if (o.lo != lo || o.width != width || o.log10 != log10 || o.counts.size() != counts.size()) {
    throw std::invalid_argument("histograms with different bins do not merge");
  }
  if (o.weighted && !weighted) {
    weighted = true;
    mass.assign(counts.begin(), counts.end());
    underflow_mass = static_cast<double>(underflow), overflow_mass = static_cast<double>(overflow);
  }
  for (std::size_t i = 0; i < counts.size(); ++i) {
    counts[i] += o.counts[i];
    if (weighted) mass[i] += o.weighted ? o.mass[i] : static_cast<double>(o.counts[i]);
  }
  underflow += o.underflow, overflow += o.overflow;
  if (weighted) {
    underflow_mass += o.weighted ? o.underflow_mass : static_cast<double>(o.underflow);
    overflow_mass += o.weighted ? o.overflow_mass : static_cast<double>(o.overflow);
  }
}

Histogram Histogram::FromJson(const nlohmann::json& j, const Histogram& like) {
  if (!j.is_object()) throw std::runtime_error("must be a histogram object");
  if (j.contains("mass")) throw std::runtime_error("a weighted histogram does not merge");
  const auto number = [&](const char* key) {
    if (!j.contains(key) || !j[key].is_number()) throw std::runtime_error(std::string("/") + key + ": must be a number");
    return j[key].get<double>();
  };
  const auto count = [&](const nlohmann::json& v, const std::string& at) {
    if (!v.is_number_unsigned() || v.get<std::uint64_t>() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())) {
      throw std::runtime_error(at + ": must be a count");
    }
    return v.get<std::int64_t>();
  };
  if (number("lo") != like.lo || number("width") != like.width || !j.contains("log10") || j["log10"] != like.log10 ||
      !j.contains("counts") || !j["counts"].is_array() || j["counts"].size() != like.counts.size()) {
    throw std::runtime_error("has other bins than this saa's (" + std::to_string(like.counts.size()) + " from " +
                             std::to_string(like.lo) + " by " + std::to_string(like.width) + ")");
  }
  Histogram h = like;
  for (std::size_t i = 0; i < h.counts.size(); ++i) h.counts[i] = count(j["counts"][i], "/counts/" + std::to_string(i));
  h.underflow = count(j.value("underflow", nlohmann::json()), "/underflow");
  h.overflow = count(j.value("overflow", nlohmann::json()), "/overflow");
  return h;
}

void AvoiderAggregate::Add(const EncounterRecord& r, double r_max_mps, double weight) {
  ++runs;
  weighted = weighted || weight != 1.0;
  weight_sum.Add(weight);
  if (r.outcome == "diverged") ++diverged;
  if (r.outcome == "error") {
    ++errors;
    return;  // no flight metrics
  }
  if (r.collision) ++collisions, collided_encounters.push_back(r.encounter), collision_weight.Add(weight);
  if (std::isfinite(r.min_rd_m)) {
    min_rd_sum_m.Add(r.min_rd_m), min_rd_weighted_sum_m.Add(weight * r.min_rd_m);
    min_rd_m.Add(r.min_rd_m, weight);
  }
  if (std::isfinite(r.max_speed_in_avoid_mps)) {
    const double over = r.max_speed_in_avoid_mps - r_max_mps;
    ++avoid_runs;
    avoid_weight.Add(weight);
    overshoot_sum_mps.Add(over);
    overshoot_weighted_sum_mps.Add(weight * over);
    overshoot_max_mps = std::max(overshoot_max_mps, over);
    overshoot_mps.Add(over, weight);
  }
  if (std::isfinite(r.time_in_avoid_s)) time_in_avoid_sum_s.Add(r.time_in_avoid_s);
  interventions_sum += static_cast<std::uint64_t>(r.interventions);
  if (r.solves > 0) solve_time_us.Add(r.solve_time_mean_us);
  solve_time_max_us = std::max(solve_time_max_us, r.solve_time_max_us);
  solver_failures += static_cast<std::uint64_t>(r.solver_failures);
  solver_stopped += static_cast<std::uint64_t>(r.solver_stopped);
  for (const auto& [status, count] : r.solver_statuses) solver_statuses[status] += static_cast<std::uint64_t>(count);
  if (std::isfinite(r.simulated_s)) simulated_s.Add(r.simulated_s);
}

void AvoiderAggregate::Merge(const AvoiderAggregate& o) {
  runs += o.runs, collisions += o.collisions, diverged += o.diverged, errors += o.errors;
  induced += o.induced, resolved += o.resolved;
  min_rd_sum_m.Add(o.min_rd_sum_m);
  min_rd_m.Merge(o.min_rd_m);
  avoid_runs += o.avoid_runs;
  overshoot_sum_mps.Add(o.overshoot_sum_mps);
  overshoot_max_mps = std::max(overshoot_max_mps, o.overshoot_max_mps);
  overshoot_mps.Merge(o.overshoot_mps);
  time_in_avoid_sum_s.Add(o.time_in_avoid_sum_s);
  interventions_sum += o.interventions_sum;
  solve_time_us.Merge(o.solve_time_us);
  solve_time_max_us = std::max(solve_time_max_us, o.solve_time_max_us);
  solver_failures += o.solver_failures, solver_stopped += o.solver_stopped;
  for (const auto& [status, count] : o.solver_statuses) solver_statuses[status] += count;
  std::vector<std::uint64_t> both;
  both.reserve(collided_encounters.size() + o.collided_encounters.size());
  std::merge(collided_encounters.begin(), collided_encounters.end(), o.collided_encounters.begin(), o.collided_encounters.end(),
             std::back_inserter(both));
  collided_encounters = std::move(both);
  simulated_s.Add(o.simulated_s);
  weighted = weighted || o.weighted;
  weight_sum.Add(o.weight_sum), collision_weight.Add(o.collision_weight), min_rd_weighted_sum_m.Add(o.min_rd_weighted_sum_m);
  avoid_weight.Add(o.avoid_weight), overshoot_weighted_sum_mps.Add(o.overshoot_weighted_sum_mps);
}

void AddRange(Ranges& ranges, std::uint64_t lo, std::uint64_t hi) {
  if (lo >= hi) return;
  ranges.emplace_back(lo, hi);
  std::sort(ranges.begin(), ranges.end());
  Ranges out;
  for (const auto& r : ranges) {
    if (!out.empty() && r.first <= out.back().second) {
      out.back().second = std::max(out.back().second, r.second);
    } else {
      out.push_back(r);
    }
  }
  ranges = std::move(out);
}

std::uint64_t RangesCount(const Ranges& ranges) {
  std::uint64_t n = 0;
  for (const auto& [lo, hi] : ranges) n += hi - lo;
  return n;
}

std::vector<std::uint64_t> ShardBlocks(const Shard& s, std::uint64_t n_blocks) {
  std::vector<std::uint64_t> blocks;
  if (s.contiguous) {
    // Shard i takes blocks [floor(i B / N), floor((i + 1) B / N)): sizes differ by at most one.
    const std::uint64_t q = n_blocks / s.count, r = n_blocks % s.count;  // i r < count² <= 10^12: no overflow
    const auto edge = [&](std::uint64_t i) { return i * q + i * r / s.count; };
    for (std::uint64_t b = edge(s.index); b < edge(s.index + 1); ++b) blocks.push_back(b);
  } else {
    for (std::uint64_t b = s.index; b < n_blocks; b += s.count) blocks.push_back(b);
  }
  return blocks;
}

std::uint64_t CampaignBlocks(const sampler::CampaignConfig& c) {
  const auto size = static_cast<std::uint64_t>(c.block_size);
  return (c.encounters + size - 1) / size;
}

std::uint64_t ShardEncounters(const sampler::CampaignConfig& c, const Shard& s) {
  const auto size = static_cast<std::uint64_t>(c.block_size);
  std::uint64_t n = 0;
  for (std::uint64_t b : ShardBlocks(s, CampaignBlocks(c))) n += std::min(size, c.encounters - b * size);
  return n;
}

Shard ParseShard(const std::string& text) {
  const std::string rule = "--shard " + text + ": must be I/N with 0 <= I < N (optionally :interleaved or :contiguous)";
  Shard s;
  std::string body = text;
  if (const std::size_t colon = body.find(':'); colon != std::string::npos) {
    const std::string layout = body.substr(colon + 1);
    if (layout == "contiguous") {
      s.contiguous = true;
    } else if (layout != "interleaved") {
      throw engine::ConfigError(rule);
    }
    body.resize(colon);
  }
  const std::size_t slash = body.find('/');
  const auto digits = [](const std::string& t) { return !t.empty() && t.size() <= 12 && t.find_first_not_of("0123456789") == std::string::npos; };
  if (slash == std::string::npos || !digits(body.substr(0, slash)) || !digits(body.substr(slash + 1))) {
    throw engine::ConfigError(rule);
  }
  s.index = std::stoull(body.substr(0, slash));
  s.count = std::stoull(body.substr(slash + 1));
  if (s.count == 0 || s.index >= s.count) throw engine::ConfigError(rule);
  if (s.count > kMaxShards) throw engine::ConfigError("--shard " + text + ": at most " + std::to_string(kMaxShards) + " shards");
  return s;
}

std::string ShardName(const Shard& s) {
  return std::to_string(s.index) + "/" + std::to_string(s.count) + (s.contiguous ? ":contiguous" : ":interleaved");
}

EncounterRecord RunEncounter(const engine::Config& encounter, std::uint64_t k, int avoider_index) {
  EncounterRecord r;
  r.encounter = k;
  r.avoider = avoider_index;
  try {
    const std::unique_ptr<engine::Avoider> avoider = avoiders::MakeAvoider(encounter.avoider.name, encounter);
    engine::Simulation sim(encounter, avoider.get());
    sim.Run();
    const engine::RunMetrics& m = sim.metrics();
    const engine::AvoidanceMetrics& a = m.avoidance;
    r.collision = m.collision();
    r.min_rd_m = m.min_rd_m;
    r.first_collision_s = m.first_collision_s();
    r.max_speed_in_avoid_mps = a.time_in_avoid_s > 0.0 ? a.max_speed_in_avoid_mps : std::numeric_limits<double>::quiet_NaN();
    r.time_in_avoid_s = a.time_in_avoid_s;
    r.time_in_coast_s = a.time_in_coast_s;
    r.interventions = a.interventions;
    r.mode_changes = a.mode_changes;
    r.first_trigger_s = a.first_trigger_s;
    r.solves = a.solves;
    r.solver_failures = a.solver_fallbacks;
    r.solver_stopped = a.solver_stopped;
    r.solver_statuses = a.solver_statuses;
    r.solve_time_mean_us = a.solves > 0 ? a.solve_time_total_us / static_cast<double>(a.solves) : 0.0;
    r.solve_time_max_us = a.solve_time_max_us;
    r.simulated_s = m.end_time_s;
    if (m.divergence != engine::Divergence::kNone) {
      r.outcome = "diverged";
      r.reason = std::string(engine::ToString(m.divergence)) + " at t = " + std::to_string(m.end_time_s) + " s";
    }
  } catch (const std::exception& e) {
    r.outcome = "error";
    r.reason = e.what();
  } catch (...) {
    r.outcome = "error";
    r.reason = "unknown exception";
  }
  return r;
}

std::string CampaignHash(const sampler::CampaignConfig& c) {
  sampler::CampaignConfig identity = c;
  identity.encounters = 0;  // a journal may be resumed for the same campaign with any count
  const std::string text = sampler::CampaignToJson(identity).dump();
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char ch : text) h = (h ^ ch) * 1099511628211ULL;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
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

json EncounterConfigJson(const sampler::CampaignConfig& c, const sampler::Encounter& e, std::uint64_t k,
                         const std::string& description, const std::string& avoider) {
  json j = {{"description", description}};
  j["encounter_model"] = {{"campaign_hash", CampaignHash(c)},
                          {"seed", c.seed},
                          {"encounter", k},
                          {"log_p", e.x.log_p},
                          {"x", sampler::ParametersToJson(sampler::ModelLayout(c.distribution), e.x)}};
  engine::Config flown = e.config;
  if (!avoider.empty()) flown.avoider.name = avoider;
  const json sections = engine::ConfigToJson(flown);  // outlives the loop
  for (const auto& [key, value] : sections.items()) j[key] = value;
  return j;
}

bool FlyBlock(const sampler::CampaignConfig& c, std::uint64_t block, int threads, const std::atomic<bool>* cancel,
              std::vector<EncounterRecord>& records) {
  const std::size_t n_avoiders = c.avoiders.size();
  const auto block_size = static_cast<std::uint64_t>(c.block_size);
  const std::uint64_t k0 = c.first + block * block_size;
  const std::uint64_t count = std::min(block_size, c.first + c.encounters - k0);
  const auto cancelled = [&] { return cancel && cancel->load(std::memory_order_relaxed); };
  records.assign(count * n_avoiders, EncounterRecord{});
  const auto tasks = static_cast<std::int64_t>(count * n_avoiders);
  // Each task is one (encounter, avoider): sampled, flown and recorded on its own.
#pragma omp parallel for schedule(dynamic, 1) num_threads(std::max(1, threads))
  for (std::int64_t t = 0; t < tasks; ++t) {
    if (cancelled()) continue;  // a stop was asked for: the block is dropped
    const std::uint64_t i = static_cast<std::uint64_t>(t) / n_avoiders;
    const int a = static_cast<int>(static_cast<std::uint64_t>(t) % n_avoiders);
    try {
      engine::Config e = sampler::SampleEncounter(c, k0 + i);
      e.avoider.name = c.avoiders[static_cast<std::size_t>(a)];
      records[static_cast<std::size_t>(t)] = RunEncounter(e, k0 + i, a);
    } catch (const std::exception& ex) {  // sampling failed: still an outcome
      EncounterRecord r;
      r.encounter = k0 + i, r.avoider = a, r.outcome = "error", r.reason = ex.what();
      records[static_cast<std::size_t>(t)] = r;
    }
  }
  return !cancelled();  // runs already finished in this block are dropped with it
}

CampaignResult RunCampaign(const sampler::CampaignConfig& c, const RunOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::size_t n_avoiders = c.avoiders.size();
  const auto block_size = static_cast<std::uint64_t>(c.block_size);
  const std::uint64_t n_blocks = CampaignBlocks(c);
  CampaignResult result;
  result.threads = std::max(1, options.threads);
  for (const std::string& name : c.avoiders) {
    AvoiderAggregate a;
    a.name = name;
    result.avoiders.push_back(std::move(a));
  }
  const auto none = std::find(c.avoiders.begin(), c.avoiders.end(), "none");
  const int none_index = none == c.avoiders.end() ? -1 : static_cast<int>(none - c.avoiders.begin());

  // Every output is opened before any work: a destination that cannot be written fails now.
  std::unique_ptr<Journal> journal;
  if (!options.journal.empty()) {
    journal = std::make_unique<Journal>(options.journal, c, n_blocks, options.resume);
    if (options.warn) {
      for (const std::string& w : journal->warnings()) options.warn(w);
    }
  }
  std::unique_ptr<OutputFile> records;
  if (!options.records.empty()) records = std::make_unique<OutputFile>(options.records);
  const auto cancelled = [&] { return options.cancel && options.cancel->load(std::memory_order_relaxed); };

  result.shard = options.shard;
  const std::vector<std::uint64_t> blocks = ShardBlocks(options.shard, n_blocks);
  const std::uint64_t to_do = ShardEncounters(c, options.shard);
  // The blocks to fly now: the shard's, less the journaled ones, up to stop_after encounters.
  std::vector<std::uint64_t> to_fly;
  std::uint64_t planned = 0;
  for (const std::uint64_t b : blocks) {
    if (journal && journal->Has(b)) continue;
    if (options.stop_after > 0 && planned >= options.stop_after) break;
    to_fly.push_back(b);
    planned += std::min(block_size, c.first + c.encounters - (c.first + b * block_size));
  }
  std::mutex journal_mutex;
  const auto append = [&](std::uint64_t b, const std::vector<EncounterRecord>& flown) {
    if (!journal) return;
    const std::lock_guard<std::mutex> lock(journal_mutex);
    journal->Append(b, flown);
  };
  if (options.executor) options.executor->Start(to_fly, append);
  std::size_t next_fly = 0;
  std::vector<EncounterRecord> block;
  for (const std::uint64_t b : blocks) {
    const std::uint64_t k0 = c.first + b * block_size;
    const std::uint64_t count = std::min(block_size, c.first + c.encounters - k0);
    if (journal && journal->Has(b)) {
      block = journal->Read(b);
      result.resumed_encounters += count;
    } else {
      if (next_fly == to_fly.size() || to_fly[next_fly] != b) break;  // stop_after reached
      ++next_fly;
      if (options.executor) {
        if (!options.executor->Next(b, block)) break;
      } else {
        if (!FlyBlock(c, b, result.threads, options.cancel, block)) break;  // a stop: the block is dropped
        append(b, block);
      }
    }
    // Reduce in encounter order: identical for any thread count, executor and interruption.
    for (std::uint64_t i = 0; i < count; ++i) {
      const EncounterRecord* row = &block[i * n_avoiders];
      const bool none_collided = none_index >= 0 && row[none_index].collision;
      for (std::size_t a = 0; a < n_avoiders; ++a) {
        AvoiderAggregate& agg = result.avoiders[a];
        agg.Add(row[a], c.base.avoider.r_max_mps);
        if (none_index >= 0 && static_cast<int>(a) != none_index) {
          agg.induced += row[a].collision && !none_collided;
          agg.resolved += !row[a].collision && none_collided;
        }
        if (records) records->Write(RecordToJson(row[a], c.avoiders).dump() + "\n");
      }
    }
    result.encounters_done += count;
    AddRange(result.covered, k0, k0 + count);
    if (options.progress) options.progress(result.encounters_done, to_do);
  }
  result.interrupted = cancelled() && result.encounters_done < to_do;  // a stop after the last block changes nothing
  if (records) records->Commit();
  result.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

json AvoiderAggregateJson(const AvoiderAggregate& a) {
  const std::uint64_t n = a.runs - a.errors;  // flights with metrics
  const Interval wilson = WilsonInterval(a.collisions, n);
  json entry = {
      {"runs", a.runs},
      {"collisions", a.collisions},
      {"collision_rate", n ? json(static_cast<double>(a.collisions) / static_cast<double>(n)) : json(nullptr)},
      {"collision_rate_ci95", {wilson.lo, wilson.hi}},
      {"collision_rate_upper95", ClopperPearsonUpper(a.collisions, n, 0.95)},
      {"min_rd_m",
       {{"mean", a.min_rd_m.total() ? json(a.min_rd_sum_m.Value() / static_cast<double>(a.min_rd_m.total())) : json(nullptr)},
        {"p01", NumberOrNull(a.min_rd_m.Quantile(0.01))},
        {"p05", NumberOrNull(a.min_rd_m.Quantile(0.05))},
        {"p50", NumberOrNull(a.min_rd_m.Quantile(0.50))},
        {"p95", NumberOrNull(a.min_rd_m.Quantile(0.95))},
        {"histogram", a.min_rd_m.ToJson()}}},
      {"velocity_overshoot_mps",
       {{"runs_with_avoid", a.avoid_runs},
        {"mean", a.avoid_runs ? json(a.overshoot_sum_mps.Value() / static_cast<double>(a.avoid_runs)) : json(nullptr)},
        {"p95", NumberOrNull(a.overshoot_mps.Quantile(0.95))},
        {"max", a.avoid_runs ? json(a.overshoot_max_mps) : json(nullptr)},
        {"histogram", a.overshoot_mps.ToJson()}}},
      {"time_in_avoid_s", {{"mean", n ? json(a.time_in_avoid_sum_s.Value() / static_cast<double>(n)) : json(nullptr)}}},
      {"interventions", {{"mean", n ? json(static_cast<double>(a.interventions_sum) / static_cast<double>(n)) : json(nullptr)}}},
      {"solve_time_us",
       {{"p50", NumberOrNull(a.solve_time_us.Quantile(0.50))},
        {"p99", NumberOrNull(a.solve_time_us.Quantile(0.99))},
        {"max", a.solve_time_max_us},
        {"histogram", a.solve_time_us.ToJson()}}},
      {"solver_failures", a.solver_failures},
      {"solver_stopped", a.solver_stopped},
      {"solver_statuses", a.solver_statuses},
      {"diverged", a.diverged},
      {"errors", a.errors},
      {"collided_encounters", a.collided_encounters},
      // Exact sums (canonical expansions: their sum is the exact total) for merging reports.
      {"sums",
       {{"min_rd_m", a.min_rd_sum_m.Canonical()},
        {"velocity_overshoot_mps", a.overshoot_sum_mps.Canonical()},
        {"time_in_avoid_s", a.time_in_avoid_sum_s.Canonical()},
        {"interventions", a.interventions_sum},
        {"simulated_s", a.simulated_s.Canonical()}}},
  };
  if (a.weighted) {
    // Each run counts weight / runs: sums estimate expectations under p (unbiasedly; the total
    // weight is near 1, not exactly), and the percentiles are those of that distribution.
    const double runs = static_cast<double>(a.runs);
    json& w = entry["weighted"];
    w["weight_total"] = a.weight_sum.Value() / runs;
    w["collision_rate"] = a.collision_weight.Value() / runs;
    w["min_rd_m"] = {{"mean", a.min_rd_weighted_sum_m.Value() / runs},
                     {"p01", NumberOrNull(a.min_rd_m.Quantile(0.01, runs))},
                     {"p05", NumberOrNull(a.min_rd_m.Quantile(0.05, runs))},
                     {"p50", NumberOrNull(a.min_rd_m.Quantile(0.50, runs))}};
    w["velocity_overshoot_mps"] = {
        {"p_avoid", a.avoid_weight.Value() / runs},
        {"mean_given_avoid",
         a.avoid_weight.Value() > 0.0 ? json(a.overshoot_weighted_sum_mps.Value() / a.avoid_weight.Value()) : json(nullptr)},
        {"p95_given_avoid", NumberOrNull(a.overshoot_mps.Quantile(0.95))}};
  }
  return entry;
}

AvoiderAggregate AvoiderAggregateFromJson(const nlohmann::json& e, const std::string& name) {
  const std::string at = "/avoiders/" + name;
  const auto fail = [&](const std::string& where, const std::string& why) -> std::runtime_error {
    return std::runtime_error(at + where + ": " + why);
  };
  const auto get = [&](const nlohmann::json& parent, const std::string& where, const char* key) -> const nlohmann::json& {
    if (!parent.is_object() || !parent.contains(key)) throw fail(where + "/" + key, "missing (a report written by a saa without merge data?)");
    return parent.at(key);
  };
  const auto count = [&](const nlohmann::json& parent, const std::string& where, const char* key) {
    const nlohmann::json& v = get(parent, where, key);
    if (!v.is_number_unsigned()) throw fail(where + "/" + key, "must be an integer >= 0");
    return v.get<std::uint64_t>();
  };
  const auto number_or = [&](const nlohmann::json& parent, const std::string& where, const char* key, double null_value) {
    const nlohmann::json& v = get(parent, where, key);
    if (v.is_null()) return null_value;
    if (!v.is_number()) throw fail(where + "/" + key, "must be a number or null");
    return v.get<double>();
  };
  const auto sum = [&](const nlohmann::json& sums, const char* key) {
    const nlohmann::json& v = get(sums, "/sums", key);
    if (!v.is_array()) throw fail(std::string("/sums/") + key, "must be an array of numbers");
    std::vector<double> terms;
    for (const nlohmann::json& t : v) {
      if (!t.is_number() || !std::isfinite(t.get<double>())) throw fail(std::string("/sums/") + key, "must be an array of numbers");
      terms.push_back(t.get<double>());
    }
    return ExactSum::FromTerms(terms);
  };
  const auto histogram = [&](const nlohmann::json& parent, const std::string& where, const Histogram& like) {
    try {
      return Histogram::FromJson(get(parent, where, "histogram"), like);
    } catch (const std::runtime_error& ex) {
      throw fail(where + "/histogram", ex.what());
    }
  };
  if (e.contains("weighted")) throw fail("/weighted", "a weighted (importance-sampled) aggregate does not merge");
  AvoiderAggregate a;
  a.name = name;
  a.runs = count(e, "", "runs"), a.collisions = count(e, "", "collisions"), a.diverged = count(e, "", "diverged");
  a.errors = count(e, "", "errors");
  if (e.contains("induced_collisions")) a.induced = count(e, "", "induced_collisions"), a.resolved = count(e, "", "resolved_collisions");
  const nlohmann::json& rd = get(e, "", "min_rd_m");
  a.min_rd_m = histogram(rd, "/min_rd_m", a.min_rd_m);
  const nlohmann::json& over = get(e, "", "velocity_overshoot_mps");
  a.avoid_runs = count(over, "/velocity_overshoot_mps", "runs_with_avoid");
  a.overshoot_max_mps = number_or(over, "/velocity_overshoot_mps", "max", -std::numeric_limits<double>::infinity());
  a.overshoot_mps = histogram(over, "/velocity_overshoot_mps", a.overshoot_mps);
  const nlohmann::json& solve = get(e, "", "solve_time_us");
  a.solve_time_max_us = number_or(solve, "/solve_time_us", "max", 0.0);
  a.solve_time_us = histogram(solve, "/solve_time_us", a.solve_time_us);
  a.solver_failures = count(e, "", "solver_failures"), a.solver_stopped = count(e, "", "solver_stopped");
  const nlohmann::json& statuses = get(e, "", "solver_statuses");
  if (!statuses.is_object()) throw fail("/solver_statuses", "must be an object of counts");
  for (const auto& [status, n] : statuses.items()) {
    if (!n.is_number_unsigned()) throw fail("/solver_statuses/" + status, "must be an integer >= 0");
    a.solver_statuses[status] = n.get<std::uint64_t>();
  }
  const nlohmann::json& collided = get(e, "", "collided_encounters");
  if (!collided.is_array()) throw fail("/collided_encounters", "must be an array");
  for (const nlohmann::json& k : collided) {
    if (!k.is_number_unsigned()) throw fail("/collided_encounters", "must hold encounter indices");
    a.collided_encounters.push_back(k.get<std::uint64_t>());
  }
  if (!std::is_sorted(a.collided_encounters.begin(), a.collided_encounters.end())) {
    throw fail("/collided_encounters", "must be in increasing order");
  }
  const nlohmann::json& sums = get(e, "", "sums");
  a.min_rd_sum_m = sum(sums, "min_rd_m");
  a.overshoot_sum_mps = sum(sums, "velocity_overshoot_mps");
  a.time_in_avoid_sum_s = sum(sums, "time_in_avoid_s");
  a.interventions_sum = count(sums, "/sums", "interventions");
  a.simulated_s = sum(sums, "simulated_s");
  // The unweighted sums of a campaign: every weight 1.
  a.weight_sum = ExactSum::FromTerms({static_cast<double>(a.runs)});
  a.collision_weight = ExactSum::FromTerms({static_cast<double>(a.collisions)});
  a.min_rd_weighted_sum_m = a.min_rd_sum_m, a.avoid_weight = ExactSum::FromTerms({static_cast<double>(a.avoid_runs)});
  a.overshoot_weighted_sum_mps = a.overshoot_sum_mps;
  if (a.collided_encounters.size() != a.collisions) throw fail("/collided_encounters", "must list one encounter per collision");
  if (static_cast<std::uint64_t>(a.min_rd_m.total()) > a.runs || a.errors > a.runs || a.collisions > a.runs - a.errors) {
    throw fail("", "its counts disagree (runs, errors, collisions, histogram)");
  }
  return a;
}

json AvoidersReportJson(const std::vector<AvoiderAggregate>& aggregates) {
  const AvoiderAggregate* none = nullptr;
  for (const AvoiderAggregate& a : aggregates) {
    if (a.name == "none") none = &a;
  }
  json avoiders = json::object();
  for (const AvoiderAggregate& a : aggregates) {
    const std::uint64_t n = a.runs - a.errors;  // flights with metrics
    json entry = AvoiderAggregateJson(a);
    if (none && &a != none) {
      const RiskRatio rr = RiskRatioKatz(a.collisions, n, none->collisions, none->runs - none->errors);
      entry["risk_ratio_vs_none"] = {{"value", rr.value}, {"ci95", {rr.ci.lo, rr.ci.hi}}};
      entry["induced_collisions"] = a.induced;
      entry["resolved_collisions"] = a.resolved;
      entry["mcnemar_p_vs_none"] = McNemarExactP(a.induced, a.resolved);
    }
    avoiders[a.name] = entry;
  }
  return avoiders;
}

json CampaignReportJson(const sampler::CampaignConfig& c, const CampaignResult& r) {
  const json avoiders = AvoidersReportJson(r.avoiders);
  double simulated = 0.0;
  for (const AvoiderAggregate& a : r.avoiders) simulated += a.simulated_s.Value();
  json ranges = json::array();
  for (const auto& [lo, hi] : r.covered) ranges.push_back({lo, hi});
  json covered = r.covered.size() > 1 ? json(nullptr) : r.covered.empty() ? json{c.first, c.first} : ranges[0];
  json report = {
      {"schema", "saa.report"},
      {"version", 1},
      {"tool_version", ToolVersion()},
      {"tool_commit", ToolCommit()},
      {"campaign_hash", CampaignHash(c)},
      {"seed", c.seed},
      {"first_encounter", c.first},
      {"encounters", r.encounters_done},
      {"encounters_requested", c.encounters},
      {"complete", r.encounters_done == c.encounters},
      {"encounters_covered", covered},
      {"covered_ranges", ranges},
      {"interrupted", r.interrupted},
      {"threads", r.threads},
      {"wall_time_s", r.wall_time_s},
      {"simulated_s", simulated},
      {"avoiders", avoiders},
      {"plugins", PluginsJson(c.avoiders)},
      {"config", sampler::CampaignToJson(c)},
  };
  if (!r.shard.whole()) {
    const std::uint64_t shard_encounters = ShardEncounters(c, r.shard);
    report["shard"] = {{"index", r.shard.index},
                       {"count", r.shard.count},
                       {"layout", r.shard.contiguous ? "contiguous" : "interleaved"},
                       {"encounters", shard_encounters},
                       {"complete", r.encounters_done == shard_encounters}};
  }
  return report;
}

std::string CampaignSummaryTable(const sampler::CampaignConfig& c, const CampaignResult& r) {
  return CampaignSummaryTable(CampaignReportJson(c, r));
}

std::string CampaignSummaryTable(const json& report) {
  std::string out;
  char line[512];
  std::snprintf(line, sizeof line, "%-14s %6s %5s %-24s %-20s %8s %8s %9s %17s %8s %5s\n", "avoider", "runs", "coll",
                "collision rate [95% CI]", "risk ratio vs none", "minRd p5", "p50", "ovr p95", "solve us p50/p99", "fallback",
                "div");
  out += line;
  for (const auto& [name, a] : report["avoiders"].items()) {
    const double rate = a["collision_rate"].is_number() ? a["collision_rate"].get<double>() : NAN;
    char rr[64] = "-";
    if (a.contains("risk_ratio_vs_none")) {
      std::snprintf(rr, sizeof rr, "%.2f [%.2f, %.2f]", a["risk_ratio_vs_none"]["value"].get<double>(),
                    a["risk_ratio_vs_none"]["ci95"][0].get<double>(), a["risk_ratio_vs_none"]["ci95"][1].get<double>());
    }
    const auto num = [](const json& v) { return v.is_number() ? v.get<double>() : NAN; };
    std::snprintf(line, sizeof line, "%-14s %6llu %5llu %6.3f [%.3f, %.3f]    %-20s %7.2fm %7.2fm %6.2fm/s %8.1f/%-8.1f %8llu %5llu\n",
                  name.c_str(), static_cast<unsigned long long>(a["runs"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(a["collisions"].get<std::uint64_t>()), rate,
                  a["collision_rate_ci95"][0].get<double>(), a["collision_rate_ci95"][1].get<double>(), rr,
                  num(a["min_rd_m"]["p05"]), num(a["min_rd_m"]["p50"]), num(a["velocity_overshoot_mps"]["p95"]),
                  num(a["solve_time_us"]["p50"]), num(a["solve_time_us"]["p99"]),
                  static_cast<unsigned long long>(a["solver_failures"].get<std::uint64_t>()),
                  static_cast<unsigned long long>(a["diverged"].get<std::uint64_t>()));
    out += line;
  }
  return out;
}

}  // namespace saa::reports
