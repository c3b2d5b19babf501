// The plugin: one registration function, named by SAA_AVOIDER_PLUGIN. `saa --plugin` calls it
// once, after checking that this library was built against its own version of saa.

#include <memory>

#include <avoiders/plugin.h>

#include "brake_and_turn.h"

namespace {

void Register(saa::avoiders::Registrar& registrar) {
  registrar.Add(saa::avoiders::AvoiderType<brake_and_turn::Settings>{
      "brake_and_turn",                                                      // name, as in --avoiders
      "stop closing on the most urgent threat and turn right of it",        // one line for the docs
      brake_and_turn::Read,                                                  // reads and checks the settings
      brake_and_turn::Write,                                                 // their JSON (the defaults)
      [](const brake_and_turn::Settings& s) -> std::unique_ptr<saa::avoiders::Avoider> {
        return std::make_unique<brake_and_turn::BrakeAndTurn>(s);           // one per campaign worker
      }});
}

}  // namespace

SAA_AVOIDER_PLUGIN("brake_and_turn", Register)
