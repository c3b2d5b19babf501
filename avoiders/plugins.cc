#include "avoiders/plugins.h"

#include <dlfcn.h>
#include <openssl/evp.h>
#include <sys/stat.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <set>

#include "avoiders/plugin.h"
#include "engine/json_input.h"

namespace saa::avoiders {
namespace {

using engine::InputError;

std::vector<PluginInfo>& Loaded() {
  static std::vector<PluginInfo> loaded;
  return loaded;
}

std::string DlError() {
  const char* e = dlerror();
  return e ? e : "unknown reason";
}

}  // namespace

std::string FileSha256(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!f) throw InputError(path + ": cannot read: " + std::strerror(errno));
  std::unique_ptr<EVP_MD_CTX, void (*)(EVP_MD_CTX*)> ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1) throw InputError(path + ": cannot start SHA-256");
  std::array<unsigned char, 1 << 16> buf;
  for (std::size_t n; (n = std::fread(buf.data(), 1, buf.size(), f.get())) > 0;) {
    if (EVP_DigestUpdate(ctx.get(), buf.data(), n) != 1) throw InputError(path + ": SHA-256 failed");
  }
  if (std::ferror(f.get())) throw InputError(path + ": cannot read: " + std::strerror(errno));
  std::array<unsigned char, EVP_MAX_MD_SIZE> md;
  unsigned int len = 0;
  if (EVP_DigestFinal_ex(ctx.get(), md.data(), &len) != 1) throw InputError(path + ": SHA-256 failed");
  std::string hex;
  for (unsigned int i = 0; i < len; ++i) {
    char two[3];
    std::snprintf(two, sizeof two, "%02x", md[i]);
    hex += two;
  }
  return hex;
}

PluginInfo LoadPlugin(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError(path + ": no such plugin file");
  if (!fs::is_regular_file(st)) throw InputError(path + ": a plugin must be a regular file (a shared library)");
  PluginInfo info;
  info.path = fs::canonical(path, ec).string();
  if (ec) throw InputError(path + ": cannot resolve the path: " + ec.message());
  for (const PluginInfo& p : Loaded()) {
    if (p.path == info.path) throw InputError(path + ": this plugin is loaded already (given twice?)");
  }
  info.sha256 = FileSha256(info.path);

  // RTLD_NOW: an unresolvable symbol fails here, with its name, not in the middle of a campaign.
  // RTLD_LOCAL: one plugin's symbols never satisfy another's. The plugin resolves saa's own
  // symbols against this executable, which exports them.
  dlerror();
  void* handle = dlopen(info.path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) throw InputError(path + ": not a loadable shared library: " + DlError());
  // From here on a rejected plugin is closed again; an accepted one stays loaded for good: its
  // avoiders' code must outlive every avoider made from it.
  struct Closer {
    void* h;
    ~Closer() {
      if (h) dlclose(h);
    }
  } closer{handle};
  using EntryPoint = const SaaPluginDescriptor* (*)();
  dlerror();
  void* symbol = dlsym(handle, SAA_PLUGIN_ENTRY_POINT);
  if (!symbol) {
    throw InputError(path + ": not a saa avoider plugin: it exports no " SAA_PLUGIN_ENTRY_POINT
                            "() entry point (define one with SAA_AVOIDER_PLUGIN, avoiders/plugin.h)");
  }
  EntryPoint entry;
  static_assert(sizeof entry == sizeof symbol);
  std::memcpy(&entry, &symbol, sizeof entry);  // POSIX: a data pointer from dlsym names a function
  const SaaPluginDescriptor* d = entry();
  if (!d) throw InputError(path + ": its " SAA_PLUGIN_ENTRY_POINT "() returned no descriptor");
  if (d->abi_version != SAA_PLUGIN_ABI_VERSION) {
    throw InputError(path + ": plugin ABI version " + std::to_string(d->abi_version) + ", but this saa loads version " +
                     std::to_string(SAA_PLUGIN_ABI_VERSION) + ": rebuild the plugin against this saa's headers");
  }
  const std::string built_for = d->saa_version ? d->saa_version : "(none)";
  if (built_for != SAA_VERSION_STRING) {
    throw InputError(path + ": built against saa " + built_for + ", but this is saa " SAA_VERSION_STRING
                            ": rebuild the plugin against this saa's headers");
  }
  info.name = d->name ? d->name : "";
  if (info.name.empty()) throw InputError(path + ": the plugin has no name");
  for (const PluginInfo& p : Loaded()) {
    if (p.name == info.name) throw InputError(path + ": a plugin named \"" + info.name + "\" is loaded already, from " + p.path);
  }
  if (!d->register_avoiders) throw InputError(path + ": the plugin has no registration function");
  Registrar registrar(info.name);
  try {
    d->register_avoiders(registrar);
  } catch (const std::exception& e) {
    throw InputError(path + ": its registration function threw: " + e.what());
  } catch (...) {
    throw InputError(path + ": its registration function threw something that is not a std::exception");
  }
  if (registrar.added().empty()) throw InputError(path + ": plugin \"" + info.name + "\" registered no avoider");
  // Every avoider checked before any is registered: a rejected plugin leaves the registry alone.
  std::set<std::string> names;
  for (const AvoiderRegistration& r : registrar.added()) {
    if (!names.insert(r.name).second) {
      throw InputError(path + ": plugin \"" + info.name + "\" registers avoider \"" + r.name + "\" twice");
    }
    try {
      CheckAvoiderRegistration(r);
    } catch (const InputError& e) {
      throw InputError(path + ": " + e.what());
    }
  }
  for (AvoiderRegistration& r : registrar.added()) {
    info.avoiders.push_back(r.name);
    RegisterAvoider(std::move(r));
  }
  closer.h = nullptr;
  Loaded().push_back(std::move(info));
  return Loaded().back();
}

const std::vector<PluginInfo>& LoadedPlugins() { return Loaded(); }

const PluginInfo* PluginOfAvoider(const std::string& name) {
  for (const PluginInfo& p : Loaded()) {
    for (const std::string& a : p.avoiders) {
      if (a == name) return &p;
    }
  }
  return nullptr;
}

}  // namespace saa::avoiders
