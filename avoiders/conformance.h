#pragma once

// The avoider contract as a check anyone can run on any registered avoider, built-in or plugin
// (`saa check-avoider NAME [--plugin LIB.so]`): the properties saa's own tests hold every
// built-in avoider to, each with a verdict and the evidence for it. Properties are checked
// QuickCheck-style: on scripted scenes and on inputs and sequences drawn at random over the whole
// domain from a printed seed, and every failure is shrunk to a minimal, replayable counterexample.

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/config.h"

namespace saa::avoiders {

/// One property of the contract and how the avoider fared.
struct PropertyVerdict {
  std::string property;  ///< short id: "bounded", "reset", "head_on", …
  std::string claim;     ///< what was checked, on what
  bool pass = false;
  std::string detail;  ///< the counterexample's reason when it fails; the evidence when it passes
  int cases = 0;       ///< inputs (or flights) it was judged on
  int sequences = 0;   ///< sequences of calls it was judged on
  /// When it fails with a replayable counterexample: the shrunk case (`saa.avoider_case`, which
  /// ReplayCase and `saa check-avoider --case FILE` run again); else null.
  nlohmann::ordered_json counterexample;
};

struct Conformance {
  std::string avoider;
  std::uint64_t seed = 0;
  std::vector<PropertyVerdict> properties;
  bool passed() const;
};

struct CheckOptions {
  std::uint64_t seed = 1;    ///< the random inputs and sequences are a function of (seed, case)
  int cases = 1000;          ///< random inputs per property; the stateful ones fly cases / 50 trials
  int shrink_budget = 2000;  ///< evaluations a shrink may spend (a process spawn counts 20)
  /// Feeds each list of calls to a fresh instance of the avoider in a new process of the same
  /// program and returns what each call gave (OutputBits), for `deterministic`'s comparison
  /// across process states. Unset: that comparison is skipped and the verdict says so.
  std::function<nlohmann::ordered_json(const nlohmann::ordered_json& lists)> other_process;
};

/// Checks the registered avoider `name`, configured from config.avoider.sections (defaults where
/// absent), against every property, in this order (docs/plugins.md has the domain and counts):
///   name            name() returns the registered name
///   defaults        it builds from its defaults, which read back unchanged
///   bounded         every command finite and within r_max, on the scripted scenes and random
///                   inputs over the whole domain of AvoiderInput
///   deterministic   bit-identical outputs from instances created at different times and places,
///                   fed the same sequences interleaved with other instances' calls, and from a
///                   fresh process (options.other_process)
///   pilot           with no threats, no tracks and no scan, a pilot within r_max passed on exactly
///   reacts          with threats, the command is not the pilot's (clipped to r_max or not) in more
///                   than 5 % of inputs
///   reset           after varied sequences and Reset(), the follow-up sequences give what a fresh
///                   instance gives, and the solver-status counts restart
///   no_exceptions   no exception escapes Command(), Reset() or solver_statuses() anywhere above
///   head_on         the shared head-on encounters (offsets 0, 0.3 and −1 m) are missed by > 0.1 m
///   paper_scenario  the paper's Section VI scenario is missed by > 0.1 m
/// An exception is held against no_exceptions only: every other property is judged on the
/// calls that returned (a flight in which one escapes fails too: it could not finish). Each
/// failure is shrunk to a minimal counterexample. The same (name, config, options) give the
/// same verdicts. Throws engine::ConfigError for an unknown name or a bad section.
Conformance CheckAvoider(const std::string& name, const engine::Config& config = {}, const CheckOptions& options = {});

/// Runs a counterexample (CheckAvoider's, or one written by hand) again: its property's verdict
/// on its calls, in this process. For a `deterministic` case recorded across processes, the
/// outputs it holds are compared with this process's. Throws engine::InputError naming `file`
/// on a malformed case.
PropertyVerdict ReplayCase(const std::string& name, const engine::Config& config, const nlohmann::json& c,
                           const std::string& file);

/// A counterexample as JSON that a reader can follow: one input per line.
std::string CounterexampleText(const nlohmann::ordered_json& c);

/// The child's side of CheckOptions::other_process: each list of cases (CaseFromJson) fed to a
/// fresh instance, and each call's OutputBits.
nlohmann::ordered_json OutputsOf(const std::string& name, const engine::Config& config, const nlohmann::json& lists);

/// The shared scenarios: one object flying straight at the UAV, exactly or offset; and the
/// paper's Section VI scenario. Both with ground-truth perception evaluated at 40 Hz, so that
/// they test the avoider, not the tracker. The pilot alone collides in each.
engine::Config HeadOnScenario(double offset_m);
engine::Config PaperScenario();

}  // namespace saa::avoiders
