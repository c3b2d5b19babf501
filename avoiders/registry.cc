#include <IpoptConfig.h>
#include <nlopt.h>

#include <algorithm>
#include <stdexcept>

#include "avoiders/avoider.h"
#include "avoiders/field.h"
#include "avoiders/guidance.h"
#include "avoiders/mpc.h"
#include "avoiders/none.h"
#include "avoiders/velocity_limit.h"
#include "avoiders/vo.h"
#include "engine/settings.h"
#include "engine/json_input.h"

namespace saa::avoiders {
namespace {

using engine::settings::SettingsReader;

struct NoSettings {};

// Each avoider's settings type as its own registration: reader, JSON form, factory.
template <class A, class Settings>
AvoiderType<Settings> BuiltIn(std::string name, std::string summary, Settings (*read)(SettingsReader),
                              nlohmann::ordered_json (*write)(const Settings&)) {
  return {std::move(name), std::move(summary), read, write,
          [](const Settings& s) -> std::unique_ptr<Avoider> { return std::make_unique<A>(s); }};
}

// The built-ins first, in this order (reports and the config reference list them so); then
// whatever RegisterAvoider adds. One explicit table: no static-initialisation self-registration.
std::vector<AvoiderRegistration>& Registry() {
  static std::vector<AvoiderRegistration> registry = [] {
    std::vector<AvoiderRegistration> r;
    r.emplace_back(AvoiderType<NoSettings>{
        "none", "the pilot alone: the stack raises alarms, but the pilot's command keeps flowing",
        [](SettingsReader reader) {
          reader.Finish();
          return NoSettings{};
        },
        [](const NoSettings&) { return nlohmann::ordered_json::object(); },
        [](const NoSettings&) -> std::unique_ptr<Avoider> { return std::make_unique<NoneAvoider>(); }});
    r.emplace_back(BuiltIn<GuidanceAvoider>("guidance", "the paper's guidance law (Eq. 26–27), solved globally with NLopt",
                                            GuidanceFromJson, GuidanceToJson));
    r.emplace_back(BuiltIn<MpcAvoider>(
        "mpc", "model-predictive control on Ipopt: deviation from the pilot plus smoothness, separation constraints",
        MpcFromJson, MpcToJson));
    r.emplace_back(BuiltIn<FieldAvoider>("field", "a Khatib-style repulsive potential field with a closing-speed term",
                                         FieldFromJson, FieldToJson));
    r.emplace_back(BuiltIn<VelocityLimitAvoider>("velocity_limit",
                                                 "autopilot-style velocity limiting from raw LIDAR returns (PX4, ArduPilot)",
                                                 VelocityLimitFromJson, VelocityLimitToJson));
    r.emplace_back(BuiltIn<VoAvoider>("vo", "velocity obstacles: ORCA half-planes and a 2-D linear program", VoFromJson, VoToJson));
    return r;
  }();
  return registry;
}

std::string ValidNames() {
  std::string out;
  for (const AvoiderRegistration& e : Registry()) out += (out.empty() ? "" : ", ") + e.name;
  return out;
}

const nlohmann::json& EmptySection() {
  static const nlohmann::json kEmpty = nlohmann::json::object();
  return kEmpty;
}

// An avoider's section as absent from the config: every key at its default.
SettingsReader DefaultsReader(const std::string& name) { return SettingsReader(EmptySection(), "defaults", "/avoider/" + name); }

SettingsReader SectionReader(const engine::Config& config, std::string_view name, const std::string& file) {
  const auto it = config.avoider.sections.find(std::string(name));
  return SettingsReader(it != config.avoider.sections.end() ? *it : EmptySection(), file, "/avoider/" + std::string(name));
}

constexpr const char* kPluginHint = " (a plugin's avoiders need --plugin LIB.so)";

bool WellFormedName(std::string_view name) {
  if (name.empty() || name.size() > 64 || name[0] < 'a' || name[0] > 'z') return false;
  return std::all_of(name.begin(), name.end(), [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_'; });
}

}  // namespace

void CheckAvoiderRegistration(const AvoiderRegistration& r) {
  const std::string who = "avoider \"" + r.name + "\"" + (r.plugin.empty() ? "" : " of plugin \"" + r.plugin + "\"");
  if (!WellFormedName(r.name)) {
    throw engine::InputError(who + ": a name must match [a-z][a-z0-9_]* (at most 64 characters)");
  }
  if (const AvoiderRegistration* taken = FindAvoider(r.name)) {
    throw engine::InputError(who + ": the name is taken by " +
                             (taken->plugin.empty() ? std::string("a built-in avoider") : "plugin \"" + taken->plugin + "\"") +
                             "; registered: " + ValidNames());
  }
  if (!r.parse) throw engine::InputError(who + ": registered without a settings reader");
  try {
    const AvoiderRegistration::Parsed defaults = r.parse(DefaultsReader(r.name));
    if (!defaults.settings.is_object()) throw std::runtime_error("its settings are not a JSON object");
    const nlohmann::json settings = defaults.settings;
    const AvoiderRegistration::Parsed again = r.parse(SettingsReader(settings, "its defaults", "/avoider/" + r.name));
    if (nlohmann::json(again.settings) != settings) {
      throw std::runtime_error("reading its default settings back gives other settings: " + settings.dump() + " became " +
                               again.settings.dump());
    }
    if (!defaults.make || !defaults.make()) throw std::runtime_error("its factory made no avoider");
  } catch (const std::exception& e) {
    throw engine::InputError(who + ": does not build from its defaults: " + e.what());
  } catch (...) {
    throw engine::InputError(who + ": does not build from its defaults: it threw something that is not a std::exception");
  }
}

void RegisterAvoider(AvoiderRegistration r) {
  CheckAvoiderRegistration(r);
  Registry().push_back(std::move(r));
}

const AvoiderRegistration* FindAvoider(std::string_view name) {
  for (const AvoiderRegistration& e : Registry()) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

std::vector<std::string> AvoiderNames() {
  std::vector<std::string> names;
  for (const AvoiderRegistration& e : Registry()) names.push_back(e.name);
  return names;
}

void ValidateAvoiderConfig(const engine::Config& config, const std::string& file) {
  if (!FindAvoider(config.avoider.name)) {
    engine::settings::FailAt(file, "/avoider/name", config.avoider.name, "unknown avoider; valid: " + ValidNames() + kPluginHint);
  }
  for (const auto& [key, value] : config.avoider.sections.items()) {
    if (!FindAvoider(key)) {
      std::string nearest;
      std::size_t best = std::string::npos;
      for (const AvoiderRegistration& e : Registry()) {
        if (const std::size_t d = engine::EditDistance(key, e.name); d < best) best = d, nearest = e.name;
      }
      engine::settings::FailAt(file, "/avoider/" + key, nlohmann::json(nlohmann::json::value_t::discarded),
                                      "unknown key; did you mean \"" + nearest + "\"? (avoiders: " + ValidNames() + ")");
    }
    FindAvoider(key)->parse(SectionReader(config, key, file));  // checks the section
  }
}

std::unique_ptr<Avoider> MakeAvoider(std::string_view name, const engine::Config& config, const std::string& file) {
  const AvoiderRegistration* e = FindAvoider(name);
  if (!e) {
    throw engine::ConfigError(file + ": /avoider/name = \"" + std::string(name) + "\": unknown avoider; valid: " + ValidNames() + kPluginHint);
  }
  return e->parse(SectionReader(config, name, file)).make();
}

void DocumentAvoiders() {
  if (!engine::settings::KeyRecorder::Current()) return;
  SettingsReader avoider(EmptySection(), "defaults", "/avoider");
  for (const AvoiderRegistration& e : Registry()) {
    avoider.Document(e.name, "object", nlohmann::json(nlohmann::json::value_t::discarded), e.summary);
    e.parse(DefaultsReader(e.name));
  }
}

std::string SolverVersions() {
  int major = 0, minor = 0, bugfix = 0;
  nlopt_version(&major, &minor, &bugfix);
  return "  NLopt " + std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix) + " (" +
         "runtime)\n  Ipopt " IPOPT_VERSION " (headers)\n";
}

nlohmann::ordered_json AvoiderDefaults() {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  for (const AvoiderRegistration& e : Registry()) {
    nlohmann::ordered_json s = e.parse(DefaultsReader(e.name)).settings;
    if (!s.empty()) out[e.name] = std::move(s);
  }
  return out;
}

}  // namespace saa::avoiders
