#pragma once

// Loading avoider plugins (avoiders/plugin.h is the plugin author's side).

#include <string>
#include <vector>

namespace saa::avoiders {

/// A loaded plugin, as reports and journals record it.
struct PluginInfo {
  std::string name;     ///< the plugin's own name (its descriptor's)
  std::string path;     ///< the file, as an absolute path
  std::string sha256;   ///< of the file's bytes, in hex: `sha256sum` prints the same
  std::vector<std::string> avoiders;  ///< the avoiders it registered, in its order
};

/// Loads the plugin at `path` and registers its avoiders. Nothing is registered unless every
/// check passes. Throws engine::InputError "PATH: reason" when: the file is missing or not a
/// regular file; it is not a shared library the dynamic linker can load (with its reason, e.g.
/// an undefined symbol); it has no SAA_AVOIDER_PLUGIN entry point; its ABI version or the saa
/// version it was built against differs from this saa's; an avoider's name is malformed or
/// clashes with a registered one; an avoider does not build from its defaults; or its
/// registration function throws. Loading the same file twice is an error too. A loaded
/// plugin stays loaded for the life of the process. Call before any work (not thread-safe).
PluginInfo LoadPlugin(const std::string& path);

/// Every plugin loaded so far, in load order.
const std::vector<PluginInfo>& LoadedPlugins();

/// The plugin that registered avoider `name`, or nullptr for a built-in or in-process one
/// (valid until the next LoadPlugin).
const PluginInfo* PluginOfAvoider(const std::string& name);

/// SHA-256 of a file's bytes in lowercase hex. Throws engine::InputError if it cannot be read.
std::string FileSha256(const std::string& path);

}  // namespace saa::avoiders
