// Shared libraries that `saa --plugin` must refuse, each for one reason (chosen at compile
// time), for the tests of the loader:
//   SAA_BAD_NO_ENTRY   exports no entry point
//   SAA_BAD_ABI        a descriptor of an unknown ABI version
//   SAA_BAD_VERSION    built against another saa version
//   SAA_BAD_CLASH      registers an avoider named like a built-in one (guidance)
//   SAA_BAD_DEFAULTS   an avoider whose factory throws on its defaults

#include <memory>
#include <stdexcept>

#include <avoiders/plugin.h>

#include "brake_and_turn.h"

namespace {

[[maybe_unused]] void Register(saa::avoiders::Registrar& registrar) {
#if defined(SAA_BAD_CLASH)
  const char* name = "guidance";
#else
  const char* name = "bad_avoider";
#endif
  registrar.Add(saa::avoiders::AvoiderType<brake_and_turn::Settings>{
      name, "a plugin saa refuses", brake_and_turn::Read, brake_and_turn::Write,
      [](const brake_and_turn::Settings& s) -> std::unique_ptr<saa::avoiders::Avoider> {
#if defined(SAA_BAD_DEFAULTS)
        if (s == brake_and_turn::Settings{}) throw std::invalid_argument("no usable defaults: set /avoider/bad_avoider");
#endif
        return std::make_unique<brake_and_turn::BrakeAndTurn>(s);
      }});
}

}  // namespace

#if defined(SAA_BAD_ABI)
extern "C" __attribute__((visibility("default"))) const SaaPluginDescriptor* saa_avoider_plugin() {
  static const SaaPluginDescriptor d{SAA_PLUGIN_ABI_VERSION + 98, SAA_VERSION_STRING, "bad_abi", &Register};
  return &d;
}
#elif defined(SAA_BAD_VERSION)
extern "C" __attribute__((visibility("default"))) const SaaPluginDescriptor* saa_avoider_plugin() {
  static const SaaPluginDescriptor d{SAA_PLUGIN_ABI_VERSION, "0.0.1", "bad_version", &Register};
  return &d;
}
#elif !defined(SAA_BAD_NO_ENTRY)
SAA_AVOIDER_PLUGIN("bad_plugin", Register)
#endif
