#pragma once

// The plotting library every page inlines: Vega, Vega-Lite and vega-embed, as their minified
// UMD bundles from npm (web/package.json pins the versions), embedded in the binary at build.

#include <string_view>

namespace saa::pages {

struct Library {
  std::string_view name;     ///< "vega", "vega-lite", "vega-embed"
  std::string_view version;  ///< as its package.json says
  std::string_view script;   ///< the minified bundle
};

/// The three bundles, in the order a page must load them.
const Library* Libraries();
inline constexpr int kLibraries = 3;

}  // namespace saa::pages
