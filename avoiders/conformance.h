#pragma once

// The avoider contract as a check anyone can run on any registered avoider, built-in or plugin
// (`saa check-avoider NAME [--plugin LIB.so]`): the properties saa's own tests hold every
// built-in avoider to, each with a verdict and the evidence for it.

#include <string>
#include <vector>

#include "engine/config.h"

namespace saa::avoiders {

/// One property of the contract and how the avoider fared.
struct PropertyVerdict {
  std::string property;  ///< short id: "bounded", "reset", "head_on", …
  std::string claim;     ///< what was checked, on what
  bool pass = false;
  std::string detail;    ///< the first counterexample when it fails; a figure when it passes
};

struct Conformance {
  std::string avoider;
  std::vector<PropertyVerdict> properties;
  bool passed() const;
};

/// Checks the registered avoider `name`, configured from config.avoider.sections (defaults where
/// absent), against every property, in this order:
///   name            name() returns the registered name
///   defaults        it builds from its defaults, which read back unchanged
///   bounded         every command finite and within r_max: 1–10 threats in 200 random scenes at
///                   three values of r_max, and 14 degenerate ones
///   deterministic   two instances fed the same inputs give bit-identical outputs
///   pilot           with no threats and no tracks, the pilot's command exactly
///   reacts          1–10 threats: the command differs from the pilot's in more than 10 of 200 scenes
///   reset           after Reset(), the same input gives a fresh instance's command, and the
///                   solver-status counts restart
///   no_exceptions   no exception escapes Command(), Reset() or solver_statuses() anywhere above
///   head_on         the shared head-on encounters (offsets 0, 0.3 and −1 m) are missed by > 0.1 m
///   paper_scenario  the paper's Section VI scenario is missed by > 0.1 m
/// An exception is held against no_exceptions only: every other property is judged on the
/// calls that returned (a flight in which one escapes fails too: it could not finish).
/// Throws engine::ConfigError for an unknown name or a bad section.
Conformance CheckAvoider(const std::string& name, const engine::Config& config = {});

/// The shared scenarios: one object flying straight at the UAV, exactly or offset; and the
/// paper's Section VI scenario. Both with ground-truth perception evaluated at 40 Hz, so that
/// they test the avoider, not the tracker. The pilot alone collides in each.
engine::Config HeadOnScenario(double offset_m);
engine::Config PaperScenario();

}  // namespace saa::avoiders
