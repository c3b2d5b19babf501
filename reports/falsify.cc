#include "reports/falsify.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>

#include "engine/config.h"
#include "reports/campaign.h"
#include "reports/estimate.h"
#include "runner/campaign.h"
#include "runner/executor.h"
#include "runner/versions.h"

namespace saa::reports {

using json = nlohmann::ordered_json;
using runner::NumberOrNull;

namespace {

constexpr std::uint64_t kNoiseEncounter = 0;  // every evaluation flies under encounter 0's noise

}  // namespace

double FalsifyObjectiveValue(const FalsifySearch& search, const std::vector<double>& scores, double log_p) {
  double v = scores.at(0);
  if (search.differential) {
    // First drive A into a collision; among A's collisions, the larger B's margin the better.
    v = scores[0] >= 0.0 ? scores[0] : scores[0] - scores.at(1);
  }
  const double floor = search.options.min_log_density;
  if (std::isfinite(floor) && log_p < floor) v += search.options.density_penalty * (floor - log_p);
  return v;
}

void CheckFalsifySearch(const FalsifySearch& search, const std::string& avoider, const std::string& differential) {
  if (avoider.empty() == differential.empty())
    throw engine::ConfigError("give --avoider NAME or --differential A,B (one of them)");
  if (search.differential && (search.avoiders.size() != 2 || search.avoiders[0] == search.avoiders[1])) {
    throw engine::ConfigError("--differential " + differential + ": must name two different avoiders, A,B");
  }
  if (!search.differential && avoider.find(',') != std::string::npos) {
    throw engine::ConfigError("--avoider " + avoider + ": one avoider (compare two with --differential A,B)");
  }
  const sampler::FalsifyOptions& o = search.options;
  if (o.budget < 1 || o.budget > sampler::kMaxEncounters) {
    throw engine::ConfigError("--budget " + std::to_string(o.budget) + ": must be in [1, " +
                              std::to_string(sampler::kMaxEncounters) + "]");
  }
  if (o.starts < 1 || o.starts > 4096)
    throw engine::ConfigError("--starts " + std::to_string(o.starts) + ": must be in [1, 4096]");
  if (o.keep < 0 || o.keep > 10000) throw engine::ConfigError("--keep " + std::to_string(o.keep) + ": must be in [0, 10000]");
  if (!(o.density_penalty >= 0.0 && o.density_penalty <= 1e6)) {
    throw engine::ConfigError("--density-penalty " + std::to_string(o.density_penalty) + ": must be in [0, 1e+06]");
  }
}

EncounterFalsification FalsifyEncounters(const sampler::CampaignConfig& c, const FalsifySearch& search) {
  const auto start = std::chrono::steady_clock::now();
  EncounterFalsification out;
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  std::atomic<double> simulated{0.0};
  // The search's instances run on the threads, each evaluating one point at a time: a point's
  // avoiders are one batch, flown in order on the instance's thread.
  const sampler::FalsifyObjective objective = [&](const sampler::StandardPoint& s, std::uint64_t) {
    sampler::FalsifyValue v;
    sampler::Encounter e;
    bool built = false;
    runner::Batch batch;
    batch.size = search.avoiders.size();
    batch.near_miss_m = c.near_miss_m;
    batch.id = [](std::uint64_t) { return std::pair<std::uint64_t, int>(kNoiseEncounter, 0); };
    batch.make = [&](std::uint64_t i) {
      if (!built) {
        e = sampler::EncounterAt(c, kNoiseEncounter, s);  // may throw: every avoider's run is then an error
        v.log_p = e.x.log_p;
        built = true;
      }
      engine::Config config = e.config;
      config.avoider.name = search.avoiders[i];
      return config;
    };
    runner::ThreadExecutor serial(1);
    std::vector<runner::EncounterRecord> records;
    serial.Fly(batch, records);
    double flown = 0.0;
    for (const runner::EncounterRecord& r : records) {
      v.scores.push_back(RunScore(r.min_rd_m, r.outcome));  // a run that failed is the worst outcome
      flown += r.simulated_s;
    }
    double now = simulated.load();
    while (!simulated.compare_exchange_weak(now, now + flown)) {
    }
    v.score = v.scores.at(0);
    v.objective = FalsifyObjectiveValue(search, v.scores, v.log_p);
    return v;
  };
  out.result = sampler::Falsify(sampler::ModelSpace(layout), objective, search.options, search.threads);
  out.simulated_s = simulated.load();
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

json FalsifyReportJson(const sampler::CampaignConfig& c, const FalsifySearch& search, const EncounterFalsification& r) {
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  json worst = json::array();
  int rank = 0;
  for (const sampler::FalsifyEvaluation& w : r.result.worst) {
    const sampler::Encounter enc = sampler::EncounterAt(c, kNoiseEncounter, w.point);
    const json config = EncounterConfigJson(
        c, enc, kNoiseEncounter,
        "falsify rank " + std::to_string(++rank) + " (" + std::string(sampler::ToString(r.result.method)) + ", evaluation " + std::to_string(w.run) +
            "); replay with saa replay FILE" + (search.differential ? " --avoider " + search.avoiders[1] + " for the other" : ""),
        search.avoiders[0]);
    json scores = json::object();
    for (std::size_t i = 0; i < search.avoiders.size(); ++i) scores[search.avoiders[i]] = NumberOrNull(w.value.scores.at(i));
    worst.push_back({{"rank", rank},
                     {"run", w.run},
                     {"instance", w.instance},
                     {"objective", NumberOrNull(w.value.objective)},
                     {"score", NumberOrNull(w.value.score)},
                     {"scores", scores},
                     {"log_p", enc.x.log_p},
                     {"x", sampler::ParametersToJson(layout, enc.x)},
                     {"config", config}});
  }
  json curve = json::array();
  for (double v : r.result.curve) curve.push_back(NumberOrNull(v));
  json instances = json::array();
  for (std::size_t i = 0; i < r.result.instance_curves.size(); ++i) {
    const sampler::FalsifyResult::InstanceCurve& ic = r.result.instance_curves[i];
    json best = json::array();
    for (double v : ic.best) best.push_back(NumberOrNull(v));
    instances.push_back({{"instance", i}, {"evaluations", ic.evaluations}, {"every", ic.step}, {"best_objective", best}});
  }
  const sampler::FalsifyOptions& o = search.options;
  const double best = r.result.worst.empty() ? NAN : r.result.worst.front().value.objective;
  return {{"schema", "saa.falsify"},
          {"version", 1},
          {"tool_version", runner::ToolVersion()},
          {"tool_commit", runner::ToolCommit()},
          {"method", std::string(sampler::ToString(r.result.method))},
          {"avoiders", search.avoiders},
          {"differential", search.differential},
          {"objective", search.differential ? "score(A) if A passes, else score(A) - score(B): lowest where A collides and B passes "
                                              "clearest"
                                            : "score: ground-truth min R_d over objects and time (m)"},
          {"perception", std::string(engine::ToString(c.base.perception.mode))},
          {"budget", o.budget},
          {"runs", r.result.runs},
          {"starts", r.result.starts},
          {"seed", o.seed},
          {"min_log_density", NumberOrNull(o.min_log_density)},
          {"density_penalty", o.density_penalty},
          {"noise_encounter", kNoiseEncounter},
          {"best_objective", NumberOrNull(best)},
          {"failures_kept", std::count_if(r.result.worst.begin(), r.result.worst.end(),
                                          [](const sampler::FalsifyEvaluation& w) { return w.value.objective < 0.0; })},
          {"threads", search.threads},
          {"wall_time_s", r.wall_time_s},
          {"simulated_s", r.simulated_s},
          {"curve", {{"every", r.result.curve_step}, {"best_objective", curve}, {"instances", instances}}},
          {"worst", worst},
          {"plugins", runner::PluginsJson(search.avoiders)},
          {"model", {{"hash", runner::CampaignHash(c)}, {"components", layout.components.size()}, {"config", sampler::CampaignToJson(c)}}}};
}

}  // namespace saa::reports
