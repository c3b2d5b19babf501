#include "reports/estimate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>

#include "engine/config.h"
#include "reports/campaign.h"
#include "runner/campaign.h"
#include "runner/versions.h"

namespace saa::reports {

using json = nlohmann::ordered_json;
using runner::EncounterRecord;
using runner::NumberOrNull;
using runner::Outcome;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// One run as the estimate journal keeps it: its record and the coordinates its score depended on.
// min R_d goes beside the record as text too: it is +inf for an encounter with nothing in it,
// which JSON's null would turn into a failure.
std::string RunText(const EncounterRecord& r, const std::vector<char>& active, const std::string& avoider) {
  std::string mask(active.size(), '0');
  for (std::size_t i = 0; i < active.size(); ++i) mask[i] = active[i] ? '1' : '0';
  char rd[32];
  std::snprintf(rd, sizeof rd, "%a", r.min_rd_m);  // hexadecimal: exact, and inf or nan when so
  return json{{"record", runner::RecordToJson(r, {avoider})}, {"min_rd_m", rd}, {"active", mask}}.dump();
}

void ParseRunText(const std::string& text, const std::string& avoider, EncounterRecord& r, std::vector<char>& active) {
  const nlohmann::json j = nlohmann::json::parse(text);
  r = runner::RecordFromJson(j.at("record"), {avoider});
  const std::string rd = j.at("min_rd_m").get<std::string>();
  char* end = nullptr;
  r.min_rd_m = std::strtod(rd.c_str(), &end);
  if (rd.empty() || end != rd.c_str() + rd.size()) throw std::invalid_argument("min_rd_m \"" + rd + "\" is not a number");
  const std::string mask = j.at("active").get<std::string>();
  if (mask.find_first_not_of("01") != std::string::npos) throw std::invalid_argument("active \"" + mask + "\" is not a 0/1 mask");
  active.assign(mask.begin(), mask.end());
  for (char& a : active) a = a == '1';
}

// The failure mode of a run, for the mixture method: the slot of its critical object (the first
// to collide, else the closest; records count objects from 1, static obstacles first), −1
// without one. Static slots are 0, 1, …; moving slots 1000, 1001, ….
constexpr int kMovingModes = 1000;
int ModeOf(int object, int statics) {
  if (object <= 0) return -1;
  return object <= statics ? object - 1 : kMovingModes + object - statics - 1;
}
std::string ModeName(int mode) {
  if (mode < 0) return "no object";
  return mode < kMovingModes ? "static[" + std::to_string(mode) + "]" : "moving[" + std::to_string(mode - kMovingModes) + "]";
}

}  // namespace

double RunScore(double min_rd_m, Outcome outcome) {
  if (outcome != Outcome::kOk || std::isnan(min_rd_m)) return -kInf;
  return min_rd_m;
}

sampler::Encounter EstimateRunEncounter(const sampler::CampaignConfig& c, const sampler::ScoredRun& run) {
  return run.has_point ? sampler::EncounterAt(c, run.run, run.point) : sampler::DrawEncounter(c, run.run);
}

void CheckEstimateOptions(const std::string& avoider, const sampler::EstimateOptions& o) {
  if (avoider.find(',') != std::string::npos) throw engine::ConfigError("--avoider " + avoider + ": one avoider per estimate");
  const auto check = [](bool ok, const std::string& option, const std::string& value, const std::string& rule) {
    if (!ok) throw engine::ConfigError(option + " " + value + ": " + rule);
  };
  check(o.relative_error >= 1e-6 && o.relative_error <= 10.0, "--relative-error", std::to_string(o.relative_error),
        "must be in [1e-06, 10]");
  check(o.max_runs >= 1 && o.max_runs <= sampler::kMaxEncounters, "--max-runs", std::to_string(o.max_runs),
        "must be in [1, " + std::to_string(sampler::kMaxEncounters) + "]");
  check(o.keep_worst >= 0 && o.keep_worst <= 10000, "--keep", std::to_string(o.keep_worst), "must be in [0, 10000]");
  check(o.ce_samples >= 10 && o.ce_samples <= 10000000, "--ce-samples", std::to_string(o.ce_samples),
        "must be in [10, 10000000]");
  check(o.ams_particles >= 2 && o.ams_particles <= 10000000, "--particles", std::to_string(o.ams_particles),
        "must be in [2, 10000000]");
  check(o.ams_kill >= 1 && o.ams_kill <= 10000000, "--kill", std::to_string(o.ams_kill), "must be in [1, 10000000]");
  check(o.ams_moves >= 1 && o.ams_moves <= 1000, "--moves", std::to_string(o.ams_moves), "must be in [1, 1000]");
  check(o.ams_kill < o.ams_particles, "--kill", std::to_string(o.ams_kill),
        "must be less than --particles " + std::to_string(o.ams_particles));
  check(o.mixture_samples >= 10 && o.mixture_samples <= 10000000, "--mixture-samples", std::to_string(o.mixture_samples),
        "must be in [10, 10000000]");
  check(o.mixture_defensive >= 0.01 && o.mixture_defensive <= 0.99, "--defensive", std::to_string(o.mixture_defensive),
        "must be in [0.01, 0.99]");
  check(o.mixture_min_elites >= 1 && o.mixture_min_elites <= 10000000, "--min-elites", std::to_string(o.mixture_min_elites),
        "must be in [1, 10000000]");
  check(o.mixture_max_components >= 1 && o.mixture_max_components <= 1000, "--max-components",
        std::to_string(o.mixture_max_components), "must be in [1, 1000]");
}

std::unique_ptr<runner::EstimateJournal> OpenEstimateJournal(const std::string& path, const sampler::CampaignConfig& c,
                                                             const std::string& avoider, const sampler::EstimateOptions& options,
                                                             bool resume, bool allow_other_build,
                                                             const std::function<void(const std::string&)>& warn) {
  auto journal = std::make_unique<runner::EstimateJournal>(
      path, EstimateJournalHeader(c, avoider, options), resume,
      [&](const std::string& text, std::uint64_t k) { CheckEstimateRunText(text, avoider, k); }, allow_other_build);
  if (warn) {
    for (const std::string& w : journal->warnings()) warn(w);
  }
  return journal;
}

EncounterEstimate EstimateCollisionRate(const sampler::CampaignConfig& c, const std::string& avoider,
                                        const sampler::EstimateOptions& options, const EstimateRunOptions& run) {
  const auto start = std::chrono::steady_clock::now();
  EncounterEstimate result;
  result.threads = std::max(1, run.threads);
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  result.aggregate.name = avoider;
  result.aggregate.near_miss_m = c.near_miss_m;
  std::vector<EncounterRecord> batch;  // the batch scored last, for `weighted`
  std::vector<sampler::ParameterVector> xs;  // and each of its runs' x
  std::uint64_t batch_first = 0;
  runner::ThreadExecutor threads(result.threads, run.cancel);
  runner::Executor& executor = run.executor ? *run.executor : threads;
  // Flies a batch of runs (or reads it from the journal); `make(i)` builds run first + i's
  // encounter.
  const auto fly = [&](std::uint64_t first, std::uint64_t n, const auto& make) {
    // The coordinates each run's score depends on, noted where this process builds the
    // encounter, and found again for runs built elsewhere (other ranks, the journal).
    std::vector<std::vector<char>> active(n);
    std::vector<char> noted(n, 0);
    std::vector<int> statics(n, 0);  // each run's static obstacles, which come first among its objects
    xs.assign(n, sampler::ParameterVector{});
    const auto note = [&](std::uint64_t i, const sampler::Encounter& e) {
      active[i] = sampler::ActiveInSpaceOrder(layout, e.x.active);
      xs[i] = e.x;
      statics[i] = static_cast<int>(std::count_if(e.config.scenario.objects.begin(), e.config.scenario.objects.end(),
                                                  [](const engine::ObjectConfig& o) { return o.label == "static"; }));
      noted[i] = 1;
    };
    std::vector<std::string> texts;
    std::vector<EncounterRecord> known;
    const bool journaled = run.journal && run.journal->Read(first, n, texts);
    if (journaled) {
      known.resize(n);
      std::vector<char> ignored;
      for (std::size_t i = 0; i < n; ++i) ParseRunText(texts.at(i), avoider, known[i], ignored);
    }
    runner::Batch b;
    b.size = n;
    b.id = [first](std::uint64_t i) { return std::pair<std::uint64_t, int>(first + i, 0); };
    b.make = [&](std::uint64_t i) {
      sampler::Encounter e = make(static_cast<std::size_t>(i));
      note(i, e);
      e.config.avoider.name = avoider;
      return e.config;
    };
    b.known = journaled ? &known : nullptr;
    b.near_miss_m = c.near_miss_m;
    std::vector<EncounterRecord> records;
    if (!executor.Fly(b, records)) throw EstimateInterrupted();  // the batch in flight is dropped
    std::vector<sampler::Evaluation> out(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (!noted[i]) {
        try {
          note(i, make(i));
        } catch (const std::exception&) {  // not built: the run is an error, scored as a failure
        }
      }
      out[i] = {RunScore(records[i].min_rd_m, records[i].outcome), std::move(active[i]), ModeOf(records[i].object, statics[i])};
    }
    if (journaled) {
      result.journaled_runs += n;
    } else if (run.journal) {
      texts.resize(n);
      for (std::size_t i = 0; i < n; ++i) texts[i] = RunText(records[i], out[i].active, avoider);
      run.journal->Append(first, texts);
    }
    // Runs are asked for in order: their outcomes extend the run table.
    if (result.outcomes.size() != first) throw std::logic_error("estimator runs out of order");
    for (const EncounterRecord& r : records) {
      result.outcomes.push_back(r.outcome);
      result.diverged += r.outcome == Outcome::kDiverged;
      result.errors += r.outcome == Outcome::kError;
      result.simulated_s += r.simulated_s;
      if (!journaled) result.flown_simulated_s += r.simulated_s;
    }
    batch = std::move(records), batch_first = first;
    return out;
  };
  sampler::Problem problem;
  problem.space = sampler::ModelSpace(layout);
  problem.score = [&](const std::vector<sampler::StandardPoint>& points, std::uint64_t first) {
    return fly(first, points.size(), [&](std::size_t i) { return sampler::EncounterAt(c, first + i, points[i]); });
  };
  problem.score_prior = [&](std::uint64_t first, std::uint64_t n) {
    return fly(first, n, [&](std::size_t i) { return sampler::DrawEncounter(c, first + i); });
  };
  problem.mode_name = ModeName;
  problem.weighted = [&](std::uint64_t k, double weight) {
    result.aggregate.Add(batch.at(k - batch_first), c.base.avoider.r_max_mps, weight);
    result.aggregate.AddEncounter(layout, xs.at(k - batch_first), batch.at(k - batch_first), weight);
  };
  if (run.journal) result.builds = run.journal->mixed_builds();
  result.estimate = sampler::RunEstimate(problem, options);
  result.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

json EstimateJournalHeader(const sampler::CampaignConfig& c, const std::string& avoider, const sampler::EstimateOptions& o) {
  json h = {{"journal", "saa.estimate"},
            {"version", 1},
            {"campaign_hash", runner::CampaignHash(c)},
            {"avoider", avoider},
            {"estimator",
             {{"method", std::string(sampler::ToString(o.method))},
              {"seed", o.seed},
              {"relative_error", o.relative_error},
              {"max_runs", o.max_runs},
              {"batch", o.batch},
              {"ce_samples", o.ce_samples},
              {"ce_rho", o.ce_rho},
              {"ce_smoothing", o.ce_smoothing},
              {"ce_max_stages", o.ce_max_stages},
              {"ce_min_sd", o.ce_min_sd},
              {"ce_min_prob_ratio", o.ce_min_prob_ratio},
              {"ce_defensive", o.ce_defensive},
              {"ams_particles", o.ams_particles},
              {"ams_kill", o.ams_kill},
              {"ams_moves", o.ams_moves},
              {"keep_worst", o.keep_worst}}}};
  // The mixture's options name only its journals, so that every other method's header is as before.
  if (o.method == sampler::EstimateMethod::kMixture) {
    json& e = h["estimator"];
    e["mixture_samples"] = o.mixture_samples, e["mixture_defensive"] = o.mixture_defensive;
    e["mixture_min_elites"] = o.mixture_min_elites, e["mixture_max_components"] = o.mixture_max_components;
  }
  // A plugin avoider is known by its name and the SHA-256 of its file, wherever the file lies.
  json plugins = json::array();
  for (json p : runner::PluginsJson({avoider})) {
    p.erase("path");
    plugins.push_back(std::move(p));
  }
  if (!plugins.empty()) h["plugins"] = std::move(plugins);
  const json build = runner::BuildJson(runner::ThisBuild());  // checked by the journal; outlives the loop
  for (const auto& [key, value] : build.items()) h[key] = value;
  return h;
}

void CheckEstimateRunText(const std::string& text, const std::string& avoider, std::uint64_t run) {
  EncounterRecord r;
  std::vector<char> active;
  ParseRunText(text, avoider, r, active);
  if (r.encounter != run)
    throw std::invalid_argument("the record of run " + std::to_string(r.encounter) + ", not of run " + std::to_string(run));
}

// The mixture's check on its own coverage: the model's failures its prior drew, weighed under
// the final proposal; null for the other methods.
json ModelFailuresJson(const sampler::Estimate& e) {
  if (e.method != sampler::EstimateMethod::kMixture) return nullptr;
  return {{"count", e.model_failures},
          {"uncovered", e.model_failures_uncovered},
          {"mean_weight", e.model_failures > 0 ? json(e.model_failure_mean_weight) : json(nullptr)}};
}

json EstimateReportJson(const sampler::CampaignConfig& c, const std::string& avoider, const sampler::EstimateOptions& options,
                        const EncounterEstimate& r) {
  const sampler::Estimate& e = r.estimate;
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  json stages = json::array();
  for (const sampler::EstimateStage& s : e.stages) {
    json st = {{"kind", s.kind}, {"runs", s.runs}, {"failures", s.failures}};
    // A level or threshold of +∞ (null) is that of encounters with nothing in them.
    if (s.kind == "ce" || s.kind == "final") st["threshold_m"] = NumberOrNull(s.threshold);
    if (s.kind == "ams_level") {
      st["level_m"] = NumberOrNull(s.threshold), st["surviving_fraction"] = s.fraction, st["acceptance"] = s.acceptance;
    }
    if (s.kind == "mixture") st["threshold_m"] = NumberOrNull(s.threshold);
    if (s.components >= 0) st["components"] = s.components;
    if (s.ess >= 0.0) st["effective_sample_size"] = s.ess, st["largest_weight_share"] = s.max_weight_share;
    stages.push_back(st);
  }
  json worst = json::array();
  for (const sampler::ScoredRun& w : e.worst) {
    const sampler::Encounter enc = EstimateRunEncounter(c, w);
    const json config = EncounterConfigJson(
        c, enc, w.run, "run " + std::to_string(w.run) + " of saa estimate (" + std::string(sampler::ToString(e.method)) + ", " + avoider + "); replay with saa replay FILE",
        avoider);
    worst.push_back({{"run", w.run},
                     {"score", NumberOrNull(w.score)},
                     {"outcome", std::string(runner::ToString(r.outcomes.at(w.run)))},
                     {"log_p", enc.x.log_p},
                     {"x", sampler::ParametersToJson(layout, enc.x)},
                     {"config", config}});
  }
  // The mixture's components: which failure modes carry the estimate.
  json components = json::array();
  for (const sampler::EstimateComponent& k : e.components) {
    components.push_back({{"mode", k.name},
                          {"weight", k.weight},
                          {"runs", k.runs},
                          {"failures", k.failures},
                          {"failure_share", k.failure_share},
                          {"effective_sample_size", k.ess}});
  }
  // The runs that estimate p, as a campaign report aggregates an avoider (weighted for ce).
  const json aggregate = r.aggregate.runs > 0 ? AvoiderAggregateJson(r.aggregate) : json(nullptr);
  json warnings = e.warnings;
  if (r.diverged + r.errors > 0) {
    warnings.push_back(std::to_string(r.diverged) + " diverged and " + std::to_string(r.errors) +
                       " failed run(s), each counted as a collision");
  }
  json report = {
      {"schema", "saa.estimate"},
      {"version", 1},
      {"tool_version", runner::ToolVersion()},
      {"tool_commit", runner::ToolCommit()},
      {"method", std::string(sampler::ToString(e.method))},
      {"avoider", avoider},
      {"perception", std::string(engine::ToString(c.base.perception.mode))},
      {"p", NumberOrNull(e.p)},
      {"std_error", NumberOrNull(e.std_error)},
      {"relative_error", NumberOrNull(e.relative_error)},
      {"ci95", {e.ci_lo, e.ci_hi}},
      {"upper95", e.upper95},
      {"interval", e.interval},
      {"target_relative_error", options.relative_error},
      {"target_reached", e.target_reached},
      {"max_runs", options.max_runs},
      {"runs", e.runs},
      {"failures", e.failures},
      {"diverged", r.diverged},
      {"errors", r.errors},
      {"reliable", warnings.empty()},
      {"warnings", warnings},
      {"notes", e.notes},
      {"seed", options.seed},
      {"threads", r.threads},
      {"wall_time_s", r.wall_time_s},
      {"simulated_s", r.simulated_s},
      {"stages", stages},
      {"components", components},
      {"model_failures", ModelFailuresJson(e)},
      {"aggregate", aggregate},
      {"worst", worst},
      {"plugins", runner::PluginsJson({avoider})},
      {"model",
       {{"hash", runner::CampaignHash(c)}, {"components", layout.components.size()}, {"config", sampler::CampaignToJson(c)}}}};
  if (!r.builds.empty()) report["builds"] = runner::BuildsJson(r.builds);  // a journal of other builds was resumed
  return report;
}

}  // namespace saa::reports
