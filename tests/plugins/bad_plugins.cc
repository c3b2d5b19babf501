// Shared libraries that `saa --plugin` must refuse once it has read their descriptor, for the
// tests of the loader (chosen at compile time):
//   SAA_BAD_CLASH      registers an avoider named like a built-in one (guidance)
//   SAA_BAD_DEFAULTS   an avoider whose factory throws on its defaults

#include <memory>
#include <stdexcept>

#include <avoiders/plugin.h>

#include "brake_and_turn.h"

namespace {

void Register(saa::avoiders::Registrar& registrar) {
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

SAA_AVOIDER_PLUGIN("bad_plugin", Register)
