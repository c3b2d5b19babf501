#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <utility>
#include <vector>

#include "engine/config.h"
#include "engine/simulation.h"
#include "runner/record.h"

namespace saa::reports {

/// A recorder's schedule: a sample every `rate_hz` (rounded to whole steps of `dt_s`, at least
/// one step), at the start and at the end.
class SampleSchedule {
 public:
  SampleSchedule(double rate_hz, double dt_s);
  /// Whether the simulation's current step is a sample (call at the start and after every step).
  bool Due(const engine::Simulation& sim) const;

 private:
  std::int64_t period_;  // steps between samples
};

/// How a trace column's cells are written: a number (kOptional: empty where the stack holds
/// none, NaN in values()), a whole number (a track id, −1 where none), a flag (0 or 1), or the
/// supervisor's mode or a zone (their enum values in values(), their names in the CSV).
enum class TraceKind { kNumber, kOptional, kInteger, kFlag, kMode, kZone };
struct TraceColumn {
  std::string name;
  TraceKind kind = TraceKind::kNumber;
};

/// Collects trace rows while a simulation runs. Columns: time, position, velocity, Euler angles,
/// rotor speeds, commanded velocity and altitude, limit flags, R_d per object, the mode and the
/// command, and per object its evaluation and the confirmed track that holds it.
class TraceRecorder {
 public:
  explicit TraceRecorder(const engine::Config& config);
  /// Appends one row for the simulation's current step.
  void Record(const engine::Simulation& sim);
  /// Records a row when one is due: at the start, every 1/sim.trace_rate_hz (rounded to whole
  /// steps) and at the end. Call it at the start and after every step.
  void Observe(const engine::Simulation& sim);
  /// The rows as CSV (what `saa replay --trace` writes): a header, then numbers to 9
  /// significant digits (time to the microsecond).
  std::string csv() const;
  const std::vector<TraceColumn>& columns() const { return columns_; }
  /// Every cell, row-major (rows() × columns().size()), at full precision.
  const std::vector<double>& values() const { return values_; }
  std::size_t rows() const { return rows_; }

 private:
  std::vector<TraceColumn> columns_;
  std::vector<double> values_;
  std::size_t rows_ = 0;
  SampleSchedule schedule_;
};

/// Runs the scenario for its duration with the avoider config.avoider.name (from the registry).
/// With `trace`, records a row every 1/sim.trace_rate_hz (rounded to whole steps) and at the end.
engine::RunMetrics RunReplay(const engine::Config& config, TraceRecorder* trace = nullptr);

/// Runs the scenario like RunReplay, calling `observe` at the start and after every step.
engine::RunMetrics RunReplay(const engine::Config& config, const std::function<void(const engine::Simulation&)>& observe);

/// The replay summary document ("schema": "saa.replay", "version": 1).
nlohmann::ordered_json ReplaySummaryJson(const engine::Config& config, const engine::RunMetrics& m);

/// A few lines for a person: min R_d per object and when, collision, max speed, divergence.
/// The flight as a campaign's record of it (critical object, evidence, cause; near misses by
/// the default margin).
runner::EncounterRecord ReplayRecord(const engine::Config& config, const engine::RunMetrics& m);
std::string ReplaySummaryText(const engine::Config& config, const engine::RunMetrics& m);

}  // namespace saa::reports
