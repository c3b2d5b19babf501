#include "runner/executor.h"

#include <omp.h>

#include <algorithm>
#include <memory>

#include "avoiders/avoider.h"
#include "engine/simulation.h"
#include "runner/ranges.h"

namespace saa::runner {

Batch Slice(const Batch& batch, std::uint64_t lo, std::uint64_t hi) {
  Batch s;
  s.size = hi - lo;
  s.id = [&batch, lo](std::uint64_t i) { return batch.id(lo + i); };
  s.make = [&batch, lo](std::uint64_t i) { return batch.make(lo + i); };
  return s;
}

namespace {

// The critical object's milestones, from the run's metrics and events (nothing in the loop).
void NoteCriticalObject(const engine::RunMetrics& m, EncounterRecord& r) {
  // The first to collide; without a collision, the closest (the first of equals).
  int critical = -1;
  for (std::size_t i = 0; i < m.objects.size(); ++i) {
    const engine::ObjectMetrics& o = m.objects[i];
    if (critical < 0) {
      critical = static_cast<int>(i);
      continue;
    }
    const engine::ObjectMetrics& c = m.objects[static_cast<std::size_t>(critical)];
    const bool better =
        o.collided() ? !c.collided() || o.first_collision_s < c.first_collision_s : !c.collided() && o.min_rd_m < c.min_rd_m;
    if (better) critical = static_cast<int>(i);
  }
  if (critical < 0) return;
  const engine::ObjectMetrics& o = m.objects[static_cast<std::size_t>(critical)];
  r.object = critical + 1;
  r.object_closest_s = o.t_min_rd_s;
  r.first_in_range_s = o.first_in_range_s, r.first_confirmed_s = o.first_confirmed_s, r.first_threat_s = o.first_threat_s;
  if (o.in_range_cycles > 0) r.tracked_share = static_cast<double>(o.tracked_cycles) / static_cast<double>(o.in_range_cycles);
  r.warning_time_s = (o.collided() ? o.first_collision_s : o.t_min_rd_s) - o.first_threat_s;
  if (!o.collided()) return;
  // The mode that flew the step into the collision: the last change strictly before it.
  engine::Mode mode = engine::Mode::kPilot;
  for (const engine::Event& e : m.events) {
    if (e.t_s >= o.first_collision_s) break;
    if (e.type == engine::EventType::kMode) mode = e.mode;
  }
  r.mode_at_collision = std::string(engine::ToString(mode));
}

}  // namespace

std::optional<EncounterRecord> RunEncounter(const engine::Config& encounter, std::uint64_t k, int avoider_index,
                                            const std::atomic<bool>* stop) {
  EncounterRecord r;
  r.encounter = k;
  r.avoider = avoider_index;
  try {
    const std::unique_ptr<engine::Avoider> avoider = avoiders::MakeAvoider(encounter.avoider.name, encounter);
    engine::Simulation sim(encounter, avoider.get());
    if (!sim.Run(stop)) return std::nullopt;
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
    NoteCriticalObject(m, r);
    if (m.divergence != engine::Divergence::kNone) {
      r.outcome = Outcome::kDiverged;
      r.reason = std::string(engine::ToString(m.divergence)) + " at t = " + std::to_string(m.end_time_s) + " s";
    }
  } catch (const std::exception& e) {
    r.outcome = Outcome::kError;
    r.reason = e.what();
  } catch (...) {
    r.outcome = Outcome::kError;
    r.reason = "unknown exception";
  }
  return r;
}

std::optional<EncounterRecord> FlyRun(const Batch& batch, std::uint64_t i, const std::atomic<bool>* stop) {
  const auto [k, avoider] = batch.id(i);
  engine::Config encounter;
  try {
    encounter = batch.make(i);
  } catch (const std::exception& e) {  // building the encounter failed: still an outcome
    EncounterRecord r;
    r.encounter = k, r.avoider = avoider, r.outcome = Outcome::kError, r.reason = e.what();
    return r;
  } catch (...) {
    EncounterRecord r;
    r.encounter = k, r.avoider = avoider, r.outcome = Outcome::kError, r.reason = "unknown exception";
    return r;
  }
  return RunEncounter(encounter, k, avoider, stop);
}

Batch BlockBatch(const sampler::CampaignConfig& c, std::uint64_t block) {
  const std::uint64_t k0 = BlockFirst(c, block), n = c.avoiders.size();
  Batch b;
  b.size = BlockEncounters(c, block) * n;
  b.id = [k0, n](std::uint64_t t) { return std::pair<std::uint64_t, int>(k0 + t / n, static_cast<int>(t % n)); };
  b.make = [&c, k0, n](std::uint64_t t) {
    engine::Config e = sampler::SampleEncounter(c, k0 + t / n);
    e.avoider.name = c.avoiders[t % n];
    return e;
  };
  return b;
}

ThreadExecutor::ThreadExecutor(int threads, const std::atomic<bool>* cancel) : threads_(std::max(1, threads)), cancel_(cancel) {}

bool ThreadExecutor::Fly(const Batch& batch, std::vector<EncounterRecord>& records) {
  if (batch.known) {
    records = *batch.known;
    return true;
  }
  if (cancelled()) return false;
  records.assign(batch.size, EncounterRecord{});
  if (threads_ == 1) {
    for (std::uint64_t i = 0; i < batch.size; ++i) {
      std::optional<EncounterRecord> r = cancelled() ? std::nullopt : FlyRun(batch, i, cancel_);
      if (!r) return false;
      records[i] = std::move(*r);
    }
    return true;
  }
  std::uint64_t skipped = 0;
  const auto n = static_cast<std::int64_t>(batch.size);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads_) reduction(+ : skipped)
  for (std::int64_t t = 0; t < n; ++t) {
    // A stop asked for before the run starts, or during it: the batch is dropped.
    std::optional<EncounterRecord> r = cancelled() ? std::nullopt : FlyRun(batch, static_cast<std::uint64_t>(t), cancel_);
    if (!r) {
      ++skipped;
      continue;
    }
    records[static_cast<std::size_t>(t)] = std::move(*r);
  }
  return skipped == 0;
}

void ThreadExecutor::Start(const sampler::CampaignConfig& c, const std::vector<std::uint64_t>&, BlockSink journal) {
  campaign_ = &c;
  journal_ = std::move(journal);
}

bool ThreadExecutor::Next(std::uint64_t block, std::vector<EncounterRecord>& records) {
  if (!Fly(BlockBatch(*campaign_, block), records)) return false;
  if (journal_) journal_(block, records);
  return true;
}

std::string ThreadExecutor::Describe() const { return std::to_string(threads_) + " thread(s)"; }

}  // namespace saa::runner
