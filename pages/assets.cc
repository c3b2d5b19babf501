#include "pages/assets.h"

// The bundles go into .rodata with the assembler's .incbin (a C++ string literal of this size
// breaks ISO C++'s limit, and a hex array of it compiles slowly). Each is followed by its end
// label; none holds "</script", which the page builder checks anyway.
#define SAA_INCBIN(sym, file)                                     \
  __asm__(".pushsection .rodata\n"                               \
          ".global " #sym "_begin\n" #sym "_begin:\n"             \
          ".incbin \"" file "\"\n"                                \
          ".global " #sym "_end\n" #sym "_end:\n"                 \
          ".byte 0\n"                                             \
          ".popsection\n")

SAA_INCBIN(saa_vega_js, SAA_VEGA_JS);
SAA_INCBIN(saa_vega_lite_js, SAA_VEGA_LITE_JS);
SAA_INCBIN(saa_vega_embed_js, SAA_VEGA_EMBED_JS);

extern "C" {
extern const char saa_vega_js_begin[], saa_vega_js_end[];
extern const char saa_vega_lite_js_begin[], saa_vega_lite_js_end[];
extern const char saa_vega_embed_js_begin[], saa_vega_embed_js_end[];
}

namespace saa::pages {

const Library* Libraries() {
  static const Library kAll[kLibraries] = {
      {"vega", SAA_VEGA_VERSION, {saa_vega_js_begin, static_cast<std::size_t>(saa_vega_js_end - saa_vega_js_begin)}},
      {"vega-lite", SAA_VEGA_LITE_VERSION,
       {saa_vega_lite_js_begin, static_cast<std::size_t>(saa_vega_lite_js_end - saa_vega_lite_js_begin)}},
      {"vega-embed", SAA_VEGA_EMBED_VERSION,
       {saa_vega_embed_js_begin, static_cast<std::size_t>(saa_vega_embed_js_end - saa_vega_embed_js_begin)}},
  };
  return kAll;
}

}  // namespace saa::pages
