#pragma once

// The public header for avoiders: the contract (engine/avoidance.h), the registration API and
// the registry. The built-in avoiders register through the same API as plugins
// (avoiders/plugin.h) and as any program that links saa::avoiders.

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/avoidance.h"
#include "engine/config.h"
#include "engine/settings.h"

namespace saa::avoiders {

using engine::Avoider;
using engine::AvoiderInput;
using engine::AvoiderOutput;

/// Reads an avoider's section of the config, /avoider/NAME: each Number, Integer, Bool, Enum …
/// call checks its key's type and rule, documents it for `saa defaults --markdown`, and leaves
/// the default in place when the file has no such key; Finish() rejects every other key,
/// suggesting the nearest. Errors are engine::ConfigError naming the file and JSON pointer.
using SettingsReader = engine::settings::SettingsReader;
using engine::settings::Any;
using engine::settings::Between;
using engine::settings::Ge;
using engine::settings::Gt;
using engine::settings::Lt;
using engine::settings::OpenBetween;
using engine::settings::Rule;

/// One kind of avoider, as registered: a name, its settings' reader (the validator), their
/// JSON form (which gives the defaults: write(read of an empty section)) and the factory.
/// Registered avoiders get the built-ins' treatment: their section is checked before any work
/// with the same error messages, `saa defaults` prints it, the config reference documents it,
/// and campaigns fly them paired with every other avoider on the same encounters.
template <class Settings>
struct AvoiderType {
  std::string name;     ///< [a-z][a-z0-9_]* (a JSON key and a --avoiders item), unique
  std::string summary;  ///< one line, for the config reference
  /// Reads and checks the section; must call Finish(). Throws engine::ConfigError.
  std::function<Settings(SettingsReader)> read;
  /// The settings as the JSON `read` accepts (every key; {} for an avoider with none).
  std::function<nlohmann::ordered_json(const Settings&)> write;
  /// A new avoider with these settings. Each campaign worker makes its own.
  std::function<std::unique_ptr<Avoider>(const Settings&)> make;
};

/// An avoider kind with its settings' type erased: what the registry holds.
struct AvoiderRegistration {
  /// One section read and checked: its settings as JSON, and a factory of avoiders with them.
  struct Parsed {
    nlohmann::ordered_json settings;
    std::function<std::unique_ptr<Avoider>()> make;
  };
  std::string name;
  std::string summary;
  std::function<Parsed(SettingsReader)> parse;
  std::string plugin;  ///< the plugin that registered it ("" for built-in and in-process ones)

  template <class Settings>
  AvoiderRegistration(AvoiderType<Settings> t)  // NOLINT(google-explicit-constructor): AvoiderType converts
      : name(std::move(t.name)), summary(std::move(t.summary)) {
    parse = [read = std::move(t.read), write = std::move(t.write), make = std::move(t.make)](SettingsReader r) {
      Settings s = read(std::move(r));
      Parsed p{write(s), nullptr};
      p.make = [make, s = std::move(s)] { return make(s); };
      return p;
    };
  }
};

/// Adds an avoider kind to the registry, after checking it: the name is well formed and not
/// taken; `parse` accepts an empty section (the defaults) and its own settings JSON, gives the
/// same settings back (write ∘ read is the identity on them), and the factory builds an
/// avoider from them. Throws engine::InputError naming the avoider and the check it failed.
/// Register before any work: the registry is read, not locked, by campaign workers.
void RegisterAvoider(AvoiderRegistration r);

/// The checks RegisterAvoider makes, without registering. Throws engine::InputError.
void CheckAvoiderRegistration(const AvoiderRegistration& r);

/// Names of every registered avoider, in registry order (built-ins first).
std::vector<std::string> AvoiderNames();

/// The registration of `name`, or nullptr.
const AvoiderRegistration* FindAvoider(std::string_view name);

/// Checks config.avoider: the name is registered and every per-avoider section is valid for its
/// avoider (unknown keys, types, ranges). Throws engine::ConfigError naming `file` and the
/// JSON pointer (/avoider/...). Call before any work.
void ValidateAvoiderConfig(const engine::Config& config, const std::string& file);

/// A new avoider of the given name, configured from config.avoider.sections[name] (defaults
/// where absent). An unknown name throws ConfigError listing the valid ones.
std::unique_ptr<Avoider> MakeAvoider(std::string_view name, const engine::Config& config,
                                     const std::string& file = "config");

/// Reads every avoider's section with defaults under the thread's engine::settings::
/// KeyRecorder (if any), so that the config reference documents them.
void DocumentAvoiders();

/// The solver libraries the avoiders were built with, one per line ("  NLopt 2.7.1\n  Ipopt …").
std::string SolverVersions();

/// The complete default settings of every avoider that has any: {"guidance": {...}, ...}.
nlohmann::ordered_json AvoiderDefaults();

}  // namespace saa::avoiders
