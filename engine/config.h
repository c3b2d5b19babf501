#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>

#include "engine/controller.h"
#include "engine/evaluation.h"
#include "engine/json_input.h"
#include "engine/perception.h"
#include "engine/scenario.h"
#include "engine/supervisor.h"
#include "engine/vehicle.h"

namespace saa::engine {

/// Bounds on what drives the cost of one simulation, checked by ConfigFromJson (a config past
/// them would run for days or exhaust memory, and is far outside what the model was built for).
inline constexpr double kMinDtS = 1e-5;                  ///< 100 kHz dynamics
inline constexpr double kMaxDurationS = 3600.0;          ///< one hour of flight per encounter
inline constexpr std::size_t kMaxObjects = 256;          ///< objects in one scenario
inline constexpr std::size_t kMaxLabelLength = 64;       ///< bytes in an object's or a pilot's label
inline constexpr std::size_t kMaxPilotSteps = 10000;     ///< pilot schedule entries
inline constexpr double kMinLidarResolutionDeg = 0.01;   ///< at most 36 000 beams a scan
inline constexpr double kMaxLidarRateHz = 1000.0;
inline constexpr double kMaxTraceRateHz = 1000.0;        ///< trace rows per simulated second

/// Simulation-loop settings.
struct SimConfig {
  double dt_s = 1e-3;               ///< fixed RK4 step; loop rates must divide 1/dt_s
  double trace_rate_hz = 100.0;     ///< trace rows per second (rounded to whole steps)
  double max_attitude_deg = 80.0;   ///< |φ| or |θ| beyond this ends the run as diverged
  std::uint64_t seed = 1;           ///< campaign seed: with `encounter`, keys every random stream
  std::uint64_t encounter = 0;      ///< encounter index k; noise depends only on (seed, k)

  bool operator==(const SimConfig&) const = default;
};

/// Which avoider flies in AVOID, and its settings. The engine reads `name` and `r_max_mps`;
/// every other key is a section named after an avoider (e.g. "guidance": {...}), kept as JSON
/// here and validated by the avoiders module (avoiders/avoider.h) before anything runs.
struct AvoiderSelection {
  std::string name = "none";
  double r_max_mps = 1.5;  ///< the paper's maximum desirable speed
  nlohmann::json sections = nlohmann::json::object();

  bool operator==(const AvoiderSelection&) const = default;
};

/// Everything one simulation needs. Every member has a default; the defaults together are the
/// paper's Section VI scenario with the OS4 vehicle.
struct Config {
  SimConfig sim;
  VehicleParams vehicle;
  ControlConfig control;
  ScenarioConfig scenario;
  ZonesConfig zones;
  PerceptionConfig perception;
  EvaluationConfig evaluation;
  SupervisorConfig supervisor;
  AvoiderSelection avoider;

  bool operator==(const Config&) const = default;
};

/// A config that breaks a rule. what(): "FILE: /json/pointer = VALUE: rule". An error raised
/// at one key (settings::FailAt) also carries the file, the pointer and the rule apart, for
/// front ends that hand them on (the Python package's exceptions); they are empty otherwise.
class ConfigError : public InputError {
 public:
  using InputError::InputError;
  ConfigError(const std::string& what, std::string in_file, std::string at_pointer, std::string broken_rule)
      : InputError(what), file(std::move(in_file)), pointer(std::move(at_pointer)), rule(std::move(broken_rule)) {}
  std::string file, pointer, rule;
};

/// JSON → Config. `file` names the source in messages. Unknown keys, wrong types, out-of-range
/// values and inconsistent combinations throw ConfigError before anything runs.
Config ConfigFromJson(const nlohmann::json& j, const std::string& file);

/// Reads a JSON config file strictly (engine/json_input.h: size, depth, duplicate keys, number
/// range, no byte-order mark); a violation throws InputError naming the file and JSON pointer.
nlohmann::json ReadConfigJson(const std::string& path);

/// Reads and parses a config file (see ConfigFromJson); unreadable or malformed JSON also
/// throws ConfigError.
Config LoadConfig(const std::string& path);

/// The complete config as JSON in reading order, every knob present;
/// ConfigFromJson(ConfigToJson(c)) == c.
nlohmann::ordered_json ConfigToJson(const Config& c);

/// Levenshtein distance, for "did you mean" suggestions.
std::size_t EditDistance(std::string_view a, std::string_view b);

}  // namespace saa::engine
