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

/// Collects CSV trace rows while a simulation runs. Columns: time, position, velocity, Euler
/// angles, rotor speeds, commanded velocity and altitude, limit flags, R_d per object.
class TraceRecorder {
 public:
  explicit TraceRecorder(const engine::Config& config);
  /// Appends one row for the simulation's current step.
  void Record(const engine::Simulation& sim);
  /// Records a row when one is due: at the start, every 1/sim.trace_rate_hz (rounded to whole
  /// steps) and at the end. Call it at the start and after every step.
  void Observe(const engine::Simulation& sim);
  const std::string& csv() const { return csv_; }
  std::size_t rows() const { return rows_; }

 private:
  std::string csv_;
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
