#pragma once

// Writing an avoider plugin: a shared library that registers avoiders with the stock `saa`
// (`saa campaign --plugin LIB.so …`). A plugin defines its avoiders against the contract in
// engine/avoidance.h, and registers them in one function named by SAA_AVOIDER_PLUGIN:
//
//   #include <avoiders/plugin.h>
//
//   void RegisterMine(saa::avoiders::Registrar& registrar) {
//     registrar.Add(saa::avoiders::AvoiderType<MySettings>{"mine", "one line", ReadMine, WriteMine, MakeMine});
//   }
//   SAA_AVOIDER_PLUGIN("mine", RegisterMine)
//
// Build it with saa_add_avoider_plugin() from the installed CMake package (find_package(saa)).
// The plugin does not link saa's libraries: it uses the ones in the `saa` that loads it, so it
// must be built against the headers of that very saa version (checked at load).
// docs/plugins.md is the full guide; examples/avoider_plugin/ a complete plugin.

#include <cstdint>
#include <string>
#include <vector>

#include "avoiders/avoider.h"
#include "engine/version.h"

/// The layout of SaaPluginDescriptor and the meaning of its fields. A loader reads
/// `abi_version` first and touches nothing else of a descriptor with another value.
#define SAA_PLUGIN_ABI_VERSION 1

namespace saa::avoiders {

/// What a plugin's registration function gets: Add() registers one avoider kind (see
/// RegisterAvoider for the checks it passes). Throwing from the registration function
/// rejects the plugin with that message.
class Registrar {
 public:
  explicit Registrar(std::string plugin) : plugin_(std::move(plugin)) {}
  void Add(AvoiderRegistration r) {
    r.plugin = plugin_;
    added_.push_back(std::move(r));
  }
  const std::string& plugin() const { return plugin_; }
  std::vector<AvoiderRegistration>& added() { return added_; }

 private:
  std::string plugin_;
  std::vector<AvoiderRegistration> added_;
};

}  // namespace saa::avoiders

extern "C" {

/// What the entry point returns. The first field is fixed for every ABI version.
struct SaaPluginDescriptor {
  std::uint32_t abi_version;  ///< SAA_PLUGIN_ABI_VERSION of the headers the plugin was built with
  const char* saa_version;    ///< SAA_VERSION_STRING of those headers: the loading saa must be the same
  const char* name;           ///< the plugin's name, as reports and journals record it
  void (*register_avoiders)(saa::avoiders::Registrar& registrar);
};

}  // extern "C"

/// The one entry point a plugin exports; saa looks it up by this name.
#define SAA_PLUGIN_ENTRY_POINT "saa_avoider_plugin"

/// Defines the plugin's entry point: `name` is its name (a string literal), `register_function`
/// a `void (saa::avoiders::Registrar&)` that adds its avoiders.
#define SAA_AVOIDER_PLUGIN(name, register_function)                                                 \
  extern "C" __attribute__((visibility("default"))) const SaaPluginDescriptor* saa_avoider_plugin() { \
    static const SaaPluginDescriptor descriptor{SAA_PLUGIN_ABI_VERSION, SAA_VERSION_STRING, name,     \
                                                &register_function};                               \
    return &descriptor;                                                                            \
  }
