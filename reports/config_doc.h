#pragma once

// The config reference and the config's JSON Schema, generated from the config readers
// themselves (engine::settings::KeyRecorder), so that neither can drift from the code.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/settings.h"

namespace saa::reports {

/// Every key a config or campaign file may hold, in reading order, as the readers declare it:
/// pointer, type, default, rule, choices and meaning.
std::vector<engine::settings::KeyInfo> ConfigKeys();

/// The unit a key's name says ("_mps" → "m/s", …), or "" when it has none.
std::string UnitOf(const std::string& key);

/// docs/config.md: one table per section (key, type, default, unit, allowed, meaning).
std::string ConfigReferenceMarkdown();

/// docs/schemas/config.schema.json: a JSON Schema (draft 2020-12) of config and campaign
/// files. It checks types, ranges, choices and unknown keys; rules between keys (γ4 < γ3,
/// loop rates dividing the step, …) only `saa validate` checks.
nlohmann::ordered_json ConfigSchema();

}  // namespace saa::reports
