#include <IpoptConfig.h>
#include <nlopt.h>

#include <functional>

#include "avoiders/avoider.h"
#include "avoiders/field.h"
#include "avoiders/guidance.h"
#include "avoiders/mpc.h"
#include "avoiders/none.h"
#include "avoiders/velocity_limit.h"
#include "avoiders/vo.h"
#include "engine/config_reader.h"

namespace saa::avoiders {
namespace {

using engine::config_internal::ObjectReader;

// One explicit table (no static-initialisation self-registration). Each entry validates and
// builds from its own section of the config: /avoider/<name>.
struct Entry {
  std::string_view name;
  std::string_view summary;  // one line, for the config reference
  std::function<std::unique_ptr<Avoider>(ObjectReader)> make;
  std::function<nlohmann::ordered_json()> defaults;  // empty: no settings
};

const std::vector<Entry>& Registry() {
  static const std::vector<Entry> kRegistry = {
      {"none", "the pilot alone: the stack raises alarms, but the pilot's command keeps flowing",
       [](ObjectReader r) {
         r.Finish();
         return std::make_unique<NoneAvoider>();
       },
       nullptr},
      {"guidance", "the paper's guidance law (Eq. 26–27), solved globally with NLopt",
       [](ObjectReader r) { return std::make_unique<GuidanceAvoider>(GuidanceFromJson(r)); },
       [] { return GuidanceToJson(GuidanceConfig{}); }},
      {"mpc", "model-predictive control on Ipopt: deviation from the pilot plus smoothness, separation constraints",
       [](ObjectReader r) { return std::make_unique<MpcAvoider>(MpcFromJson(r)); }, [] { return MpcToJson(MpcConfig{}); }},
      {"field", "a Khatib-style repulsive potential field with a closing-speed term",
       [](ObjectReader r) { return std::make_unique<FieldAvoider>(FieldFromJson(r)); },
       [] { return FieldToJson(FieldConfig{}); }},
      {"velocity_limit", "autopilot-style velocity limiting from raw LIDAR returns (PX4, ArduPilot)",
       [](ObjectReader r) { return std::make_unique<VelocityLimitAvoider>(VelocityLimitFromJson(r)); },
       [] { return VelocityLimitToJson(VelocityLimitConfig{}); }},
      {"vo", "velocity obstacles: ORCA half-planes and a 2-D linear program",
       [](ObjectReader r) { return std::make_unique<VoAvoider>(VoFromJson(r)); }, [] { return VoToJson(VoConfig{}); }},
  };
  return kRegistry;
}

const Entry* Find(std::string_view name) {
  for (const Entry& e : Registry()) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

std::string ValidNames() {
  std::string out;
  for (const Entry& e : Registry()) out += (out.empty() ? "" : ", ") + std::string(e.name);
  return out;
}

ObjectReader SectionReader(const engine::Config& config, std::string_view name, const std::string& file) {
  static const nlohmann::json kEmpty = nlohmann::json::object();
  const auto it = config.avoider.sections.find(std::string(name));
  return ObjectReader(it != config.avoider.sections.end() ? *it : kEmpty, file, "/avoider/" + std::string(name));
}

}  // namespace

std::vector<std::string> AvoiderNames() {
  std::vector<std::string> names;
  for (const Entry& e : Registry()) names.emplace_back(e.name);
  return names;
}

void ValidateAvoiderConfig(const engine::Config& config, const std::string& file) {
  if (!Find(config.avoider.name)) {
    engine::config_internal::FailAt(file, "/avoider/name", config.avoider.name, "unknown avoider; valid: " + ValidNames());
  }
  for (const auto& [key, value] : config.avoider.sections.items()) {
    if (!Find(key)) {
      std::string nearest;
      std::size_t best = std::string::npos;
      for (const Entry& e : Registry()) {
        if (const std::size_t d = engine::EditDistance(key, e.name); d < best) best = d, nearest = e.name;
      }
      engine::config_internal::FailAt(file, "/avoider/" + key, nlohmann::json(nlohmann::json::value_t::discarded),
                                      "unknown key; did you mean \"" + nearest + "\"? (avoiders: " + ValidNames() + ")");
    }
    MakeAvoider(key, config, file);  // parses and checks the section
  }
}

std::unique_ptr<Avoider> MakeAvoider(std::string_view name, const engine::Config& config, const std::string& file) {
  const Entry* e = Find(name);
  if (!e) {
    throw engine::ConfigError(file + ": /avoider/name = \"" + std::string(name) + "\": unknown avoider; valid: " + ValidNames());
  }
  return e->make(SectionReader(config, name, file));
}

void DocumentAvoiders() {
  if (!engine::config_internal::KeyRecorder::Current()) return;
  static const nlohmann::json kEmpty = nlohmann::json::object();
  ObjectReader avoider(kEmpty, "defaults", "/avoider");
  for (const Entry& e : Registry()) {
    avoider.Document(e.name, "object", nlohmann::json(nlohmann::json::value_t::discarded), e.summary);
    e.make(ObjectReader(kEmpty, "defaults", "/avoider/" + std::string(e.name)));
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
  for (const Entry& e : Registry()) {
    if (e.defaults) out[std::string(e.name)] = e.defaults();
  }
  return out;
}

}  // namespace saa::avoiders
