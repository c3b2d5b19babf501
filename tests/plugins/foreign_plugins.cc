// Shared libraries that are no plugin of this saa, refused before the loader calls anything but
// their entry point (chosen at compile time):
//   SAA_BAD_NO_ENTRY   exports no entry point
//   SAA_BAD_ABI        a descriptor of another ABI version
//   SAA_BAD_VERSION    this ABI, but built against another saa version
// Only a descriptor's first field is common to every ABI version, so these declare the layout
// themselves instead of including avoiders/plugin.h, under the name every version's header
// gives it: the entry point's type is then the one the loader calls (UBSan's function check
// compares the two by name).

#include <cstdint>

#include "engine/version.h"

extern "C" {

struct SaaPluginDescriptor {
  std::uint32_t abi_version;
  const char* saa_version;
  const char* name;
  void (*register_avoiders)(void*);
};

#if defined(SAA_BAD_NO_ENTRY)
__attribute__((visibility("default"))) int not_a_plugin() { return 0; }
#else
__attribute__((visibility("default"))) const SaaPluginDescriptor* saa_avoider_plugin() {
#if defined(SAA_BAD_ABI)
  static const SaaPluginDescriptor d{99, SAA_VERSION_STRING, "bad_abi", nullptr};
#else
  static const SaaPluginDescriptor d{1, "0.0.1", "bad_version", nullptr};
#endif
  return &d;
}
#endif

}  // extern "C"
