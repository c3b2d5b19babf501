#pragma once

// saa falsify: the falsification search (sampler/falsify.h) over a campaign's encounter model,
// for one avoider (lowest ground-truth min R_d) or a pair (--differential A,B: where A collides
// and B passes clearest). Every evaluation flies under the sensor noise of encounter 0, so the
// score is a deterministic function of x and every kept encounter replays to it exactly.

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sampler/falsify.h"
#include "sampler/sampler.h"

namespace saa::reports {

struct FalsifySearch {
  std::vector<std::string> avoiders;  ///< one, or A and B for a differential search
  bool differential = false;
  sampler::FalsifyOptions options;
  int threads = 1;
};

struct EncounterFalsification {
  sampler::FalsifyResult result;
  double wall_time_s = 0.0, simulated_s = 0.0;
};

/// Checks a search as the caller asked for it: `avoider` (one) or `differential` ("A,B"), the one
/// given already split into search.avoiders, and the budget, starts, keep and penalty within
/// their ranges. Throws engine::ConfigError naming the option as the command line spells it.
void CheckFalsifySearch(const FalsifySearch& search, const std::string& avoider, const std::string& differential);

/// The objective's value from the avoiders' scores and log p (exposed for tests).
double FalsifyObjectiveValue(const FalsifySearch& search, const std::vector<double>& scores, double log_p);

EncounterFalsification FalsifyEncounters(const sampler::CampaignConfig& c, const FalsifySearch& search);

/// The report document ("schema": "saa.falsify", "version": 1).
nlohmann::ordered_json FalsifyReportJson(const sampler::CampaignConfig& c, const FalsifySearch& search,
                                         const EncounterFalsification& r);

}  // namespace saa::reports
