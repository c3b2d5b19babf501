#include "runner/executor.h"

#include <omp.h>

#include <algorithm>
#include <array>
#include <exception>
#include <limits>
#include <memory>
#include <stdexcept>
#include <tuple>

#include "avoiders/avoider.h"
#include "engine/simulation.h"
#include "runner/cause.h"
#include "runner/ranges.h"

namespace saa::runner {

Batch Slice(const Batch& batch, std::uint64_t lo, std::uint64_t hi) {
  Batch s;
  s.size = hi - lo;
  s.id = [&batch, lo](std::uint64_t i) { return batch.id(lo + i); };
  s.make = [&batch, lo](std::uint64_t i) { return batch.make(lo + i); };
  s.near_miss_m = batch.near_miss_m;
  return s;
}

namespace {

// The mode that flew the step into time t: the last change strictly before it.
engine::Mode ModeBefore(const std::vector<engine::Event>& events, double t) {
  engine::Mode mode = engine::Mode::kPilot;
  for (const engine::Event& e : events) {
    if (e.t_s >= t) break;
    if (e.type == engine::EventType::kMode) mode = e.mode;
  }
  return mode;
}

// NaN for a snapshot never taken.
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
double BearingDeg(const engine::Snapshot& s) { return s.known() ? engine::RadToDeg(s.BearingRad()) : kNaN; }
double Speed(const engine::Snapshot& s) { return s.known() ? s.ObjectSpeedMps() : kNaN; }
double RelativeSpeed(const engine::Snapshot& s) { return s.known() ? s.RelativeSpeedMps() : kNaN; }

void NoteCause(EncounterRecord& r, double r_max_mps, double near_miss_m) {
  if (!NeedsCause(r, near_miss_m)) return;
  const CauseFinding f = Attribute(r, r_max_mps);
  r.cause = std::string(ToString(f.cause)), r.cause_detail = std::string(f.detail);
}

void NoteCriticalObject(const engine::Config& encounter, const engine::RunMetrics& m, EncounterRecord& r) {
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
  r.pilot = encounter.scenario.pilot.label;
  r.first_fallback_s = m.avoidance.first_fallback_s;
  if (critical < 0) return;
  const engine::ObjectMetrics& o = m.objects[static_cast<std::size_t>(critical)];
  r.object = critical + 1;
  r.object_class = encounter.scenario.objects[static_cast<std::size_t>(critical)].label;
  r.object_closest_s = o.t_min_rd_s;
  r.first_in_range_s = o.first_in_range_s, r.first_confirmed_s = o.first_confirmed_s, r.first_threat_s = o.first_threat_s;
  r.first_in_view_s = o.first_in_view_s, r.first_return_s = o.first_return_s, r.last_confirmed_s = o.last_confirmed_s;
  r.tracked_at_contact = o.tracked_at_contact, r.in_view_at_contact = o.in_view_at_contact;
  if (o.in_range_cycles > 0) r.tracked_share = static_cast<double>(o.tracked_cycles) / static_cast<double>(o.in_range_cycles);
  const double contact = o.collided() ? o.first_collision_s : o.t_min_rd_s;
  r.warning_time_s = contact - o.first_threat_s;
  r.mode_at_contact = std::string(engine::ToString(ModeBefore(m.events, contact)));
  r.approach_bearing_deg = engine::RadToDeg(o.approach_bearing_rad);
  r.object_speed_at_threat_mps = Speed(o.at_first_threat);
  r.relative_speed_at_threat_mps = RelativeSpeed(o.at_first_threat);
  r.bearing_at_threat_deg = BearingDeg(o.at_first_threat);
  r.object_speed_at_contact_mps = Speed(o.at_contact);
  r.relative_speed_at_contact_mps = RelativeSpeed(o.at_contact);
  r.bearing_at_contact_deg = BearingDeg(o.at_contact);
  r.time_in_omega_s = o.time_in_omega_s, r.time_in_a_s = o.time_in_a_s, r.time_in_c_s = o.time_in_c_s;
  r.omega_depth_m = std::max(0.0, -o.min_rd_m);
  if (o.at_first_threat.known()) {
    r.escape_speed_mps = EscapeSpeed(o.at_first_threat, encounter.zones.gamma4_m, 0.0, m.end_time_s - o.at_first_threat.t_s);
  }
}

}  // namespace

EncounterRecord ErrorRecord(std::uint64_t k, int avoider_index, std::string reason, double near_miss_m) {
  EncounterRecord r;
  r.encounter = k, r.avoider = avoider_index, r.outcome = Outcome::kError, r.reason = std::move(reason);
  NoteCause(r, 0.0, near_miss_m);
  return r;
}

EncounterRecord RecordOf(const engine::Config& encounter, const engine::RunMetrics& m, std::uint64_t k, int avoider_index,
                         double near_miss_m) {
  EncounterRecord r;
  r.encounter = k;
  r.avoider = avoider_index;
  const engine::AvoidanceMetrics& a = m.avoidance;
  r.collision = m.collision();
  r.min_rd_m = m.min_rd_m;
  r.first_collision_s = m.first_collision_s();
  r.max_speed_in_avoid_mps = a.time_in_avoid_s > 0.0 ? a.max_speed_in_avoid_mps : std::numeric_limits<double>::quiet_NaN();
  r.time_in_avoid_s = a.time_in_avoid_s;
  r.time_in_coast_s = a.time_in_coast_s;
  r.path_deviation_m = a.max_path_deviation_m;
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
  NoteCriticalObject(encounter, m, r);
  if (m.divergence != engine::Divergence::kNone) {
    r.outcome = Outcome::kDiverged;
    r.reason = std::string(engine::ToString(m.divergence)) + " at t = " + std::to_string(m.end_time_s) + " s";
  }
  NoteCause(r, encounter.avoider.r_max_mps, near_miss_m);
  return r;
}

namespace {

// The error record of a run that threw `error`: its message, if it is a std::exception.
EncounterRecord ErrorRecordOf(std::exception_ptr error, std::uint64_t k, int avoider_index, double near_miss_m) {
  try {
    std::rethrow_exception(error);
  } catch (const std::exception& e) {
    return ErrorRecord(k, avoider_index, e.what(), near_miss_m);
  } catch (...) {
    return ErrorRecord(k, avoider_index, "unknown exception", near_miss_m);
  }
}

}  // namespace

std::optional<EncounterRecord> RunEncounter(const engine::Config& encounter, std::uint64_t k, int avoider_index,
                                            const std::atomic<bool>* stop, double near_miss_m) {
  try {
    const std::unique_ptr<engine::Avoider> avoider = avoiders::MakeAvoider(encounter.avoider.name, encounter);
    engine::Simulation sim(encounter, avoider.get());
    if (!sim.Run(stop)) return std::nullopt;
    return RecordOf(encounter, sim.metrics(), k, avoider_index, near_miss_m);
  } catch (...) {
    return ErrorRecordOf(std::current_exception(), k, avoider_index, near_miss_m);
  }
}

Batch BlockBatch(const sampler::CampaignConfig& c, std::uint64_t block) {
  const std::uint64_t k0 = BlockFirst(c, block), n = c.avoiders.size();
  Batch b;
  b.size = BlockEncounters(c, block) * n;
  b.near_miss_m = c.near_miss_m;
  b.id = [k0, n](std::uint64_t t) { return std::pair<std::uint64_t, int>(k0 + t / n, static_cast<int>(t % n)); };
  b.make = [&c, k0, n](std::uint64_t t) {
    engine::Config e = sampler::SampleEncounter(c, k0 + t / n);
    e.avoider.name = c.avoiders[t % n];
    return e;
  };
  return b;
}

bool FlyRuns(const Batch& batch, std::uint64_t lo, std::uint64_t hi, std::span<EncounterRecord> records,
             const std::atomic<bool>* stop) {
  constexpr std::uint64_t kMaxLanes = 4;
  if (hi < lo || hi - lo > kMaxLanes || records.size() != hi - lo) {
    throw std::invalid_argument("FlyRuns: at most four runs, one record each");
  }
  // Each run's encounter, avoider and simulation, built as RunEncounter builds them; a run whose
  // building throws has its error record now and does not fly.
  struct Lane {
    engine::Config encounter;
    std::unique_ptr<engine::Avoider> avoider;
    std::optional<engine::Simulation> sim;
    std::uint64_t k = 0;
    int avoider_index = 0;
  };
  std::array<Lane, kMaxLanes> lanes;
  std::array<engine::Simulation*, kMaxLanes> flying{};
  std::array<std::size_t, kMaxLanes> slot{};  // flying[j] is run lo + slot[j]
  std::size_t n = 0;
  for (std::uint64_t i = lo; i < hi; ++i) {
    Lane& lane = lanes[i - lo];
    std::tie(lane.k, lane.avoider_index) = batch.id(i);
    try {
      lane.encounter = batch.make(i);
      lane.avoider = avoiders::MakeAvoider(lane.encounter.avoider.name, lane.encounter);
      lane.sim.emplace(lane.encounter, lane.avoider.get());
      flying[n] = &*lane.sim, slot[n] = i - lo, ++n;
    } catch (...) {  // building the encounter failed: still an outcome
      records[i - lo] = ErrorRecordOf(std::current_exception(), lane.k, lane.avoider_index, batch.near_miss_m);
    }
  }
  std::array<std::exception_ptr, kMaxLanes> errors{};
  if (!engine::FlyInLockstep(std::span(flying.data(), n), std::span(errors.data(), n), stop)) return false;
  for (std::size_t j = 0; j < n; ++j) {
    const Lane& lane = lanes[slot[j]];
    records[slot[j]] = errors[j] ? ErrorRecordOf(errors[j], lane.k, lane.avoider_index, batch.near_miss_m)
                                 : RecordOf(lane.encounter, lane.sim->metrics(), lane.k, lane.avoider_index, batch.near_miss_m);
  }
  return true;
}

ThreadExecutor::ThreadExecutor(int threads, const std::atomic<bool>* cancel, int lanes)
    : threads_(std::max(1, threads)), lanes_(lanes > 0 ? std::min(lanes, 4) : engine::LockstepWidth()), cancel_(cancel) {}

bool ThreadExecutor::Fly(const Batch& batch, std::vector<EncounterRecord>& records) {
  if (batch.known) {
    records = *batch.known;
    return true;
  }
  if (cancelled()) return false;
  records.assign(batch.size, EncounterRecord{});
  // Runs lo .. lo + lanes_ − 1 fly together, in lockstep; a chunk's runs are the same on any
  // thread count, and its records are each run's own whatever the chunk.
  const auto width = static_cast<std::uint64_t>(lanes_);
  const auto chunks = static_cast<std::int64_t>((batch.size + width - 1) / width);
  const auto fly = [&](std::int64_t c) {
    const std::uint64_t lo = static_cast<std::uint64_t>(c) * width, hi = std::min(batch.size, lo + width);
    // A stop asked for before the runs start, or during them: the batch is dropped.
    return !cancelled() && FlyRuns(batch, lo, hi, std::span(records).subspan(lo, hi - lo), cancel_);
  };
  if (threads_ == 1) {
    for (std::int64_t c = 0; c < chunks; ++c) {
      if (!fly(c)) return false;
    }
    return true;
  }
  std::uint64_t skipped = 0;
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads_) reduction(+ : skipped)
  for (std::int64_t c = 0; c < chunks; ++c) skipped += !fly(c);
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
