#pragma once

// The verdicts CI gates on: `saa gate` (is an avoider's collision rate provably low enough?),
// `saa compare` (is NEW significantly worse, or better, than BASE?), and the document of
// `saa check-avoider` (does an avoider keep the contract?).

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "engine/config.h"
#include "reports/report.h"

namespace saa::avoiders {
struct Conformance;
}

namespace saa::reports {

/// A verdict and the one line that explains it (without a newline).
struct Verdict {
  bool pass = false;
  std::string line;
  std::string details;  ///< printed after the line (compare: both sides' causes); may be empty
};

/// Passes when the one-sided Clopper–Pearson upper bound at `confidence` on the avoider's
/// collision rate (collisions and failed runs over runs) is at most `max_rate`. Throws
/// engine::InputError when the report has no such avoider.
Verdict GateCampaign(const CampaignReport& report, const std::string& avoider, double max_rate, double confidence);

/// Passes when the estimate has a p, its one-sided 95 % upper bound is at most `max_rate`, and
/// it is reliable (no warnings) or `accept_unreliable` says a warned estimate may pass; the line
/// names the first warning either way. Throws engine::InputError when the estimate is of another
/// avoider, or `confidence` is not 0.95 (an estimate carries its 95 % bound only).
Verdict GateEstimate(const EstimateReport& report, const std::string& avoider, double max_rate, double confidence,
                     bool accept_unreliable = false);

/// Either gate, by the report's kind (`accept_unreliable` is for estimates only).
Verdict Gate(const AnyReport& report, const std::string& avoider, double max_rate, double confidence,
             bool accept_unreliable = false);

/// How two avoiders' collisions compare. Paired when both reports hold the same encounters of
/// the same campaign (hash, seed, first encounter, count and covered ranges): then the exact
/// McNemar test on the encounters that collide in one only; else a two-proportion z-test.
struct Comparison {
  bool paired = false;
  std::uint64_t only_base = 0, only_new = 0;  ///< paired: discordant encounters
  double p_worse = 1.0;                       ///< one-sided p-value for "NEW collides more often"
  double p_better = 1.0;                      ///< one-sided p-value for "NEW collides less often"
  std::string how;                            ///< the test and its counts, for a person
};
Comparison CompareCollisions(const CampaignReport& base, const AvoiderCounts& a0, const CampaignReport& fresh,
                             const AvoiderCounts& a1);

/// Fails when NEW is significantly worse than BASE at level `alpha`, and, with
/// `require_better`, also unless it is significantly better. `base_avoider` empty: the same as
/// `avoider`. Throws engine::InputError when a report lacks its avoider.
Verdict Compare(const CampaignReport& base, const CampaignReport& fresh, const std::string& avoider, std::string base_avoider,
                double alpha, bool require_better);

/// The config a contract check of avoider `name` runs with: `config` (read from `source`), once
/// `name` is registered and its section valid. Throws engine::ConfigError naming `source`.
engine::Config CheckAvoiderConfig(const engine::Config& config, const std::string& source, const std::string& name);

/// A contract check's document ("schema": "saa.check_avoider", "version": 2) for a check of
/// `cases` cases. Each failing property's "counterexample" is its case itself and "reproduce"
/// is null: `saa check-avoider` replaces them with the file it writes the case to and the
/// command that replays it.
nlohmann::ordered_json CheckAvoiderJson(const avoiders::Conformance& c, int cases);

}  // namespace saa::reports
