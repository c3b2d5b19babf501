#pragma once

// The public header for avoiders: the contract (engine/avoidance.h) and the registry.

#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/avoidance.h"
#include "engine/config.h"

namespace saa::avoiders {

using engine::Avoider;
using engine::AvoiderInput;
using engine::AvoiderOutput;

/// Names of every registered avoider, in registry order.
std::vector<std::string> AvoiderNames();

/// Checks config.avoider: the name is registered and every per-avoider section is valid for its
/// avoider (unknown keys, types, ranges). Throws engine::ConfigError naming `file` and the
/// JSON pointer (/avoider/...). Call before any work.
void ValidateAvoiderConfig(const engine::Config& config, const std::string& file);

/// A new avoider of the given name, configured from config.avoider.sections[name] (defaults
/// where absent). An unknown name throws ConfigError listing the valid ones.
std::unique_ptr<Avoider> MakeAvoider(std::string_view name, const engine::Config& config,
                                     const std::string& file = "config");

/// Reads every avoider's section with defaults under the thread's engine::config_internal::
/// KeyRecorder (if any), so that the config reference documents them.
void DocumentAvoiders();

/// The solver libraries the avoiders were built with, one per line ("  NLopt 2.7.1\n  Ipopt …").
std::string SolverVersions();

/// The complete default settings of every avoider that has any: {"guidance": {...}, ...}.
nlohmann::ordered_json AvoiderDefaults();

}  // namespace saa::avoiders
