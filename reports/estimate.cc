#include "reports/estimate.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "engine/config.h"
#include "reports/campaign.h"
#include "reports/replay.h"
#include "reports/versions.h"

namespace saa::reports {

using json = nlohmann::ordered_json;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// One run as text, for a BatchRunner: its record and the coordinates its score depended on.
// min R_d goes beside the record as text too: it is +inf for an encounter with nothing in it,
// which JSON's null would turn into a failure.
std::string RunText(const EncounterRecord& r, const std::vector<char>& active, const std::string& avoider) {
  std::string mask(active.size(), '0');
  for (std::size_t i = 0; i < active.size(); ++i) mask[i] = active[i] ? '1' : '0';
  char rd[32];
  std::snprintf(rd, sizeof rd, "%a", r.min_rd_m);  // hexadecimal: exact, and inf or nan when so
  return json{{"record", RecordToJson(r, {avoider})}, {"min_rd_m", rd}, {"active", mask}}.dump();
}

void ParseRunText(const std::string& text, const std::string& avoider, EncounterRecord& r, std::vector<char>& active) {
  const nlohmann::json j = nlohmann::json::parse(text);
  r = RecordFromJson(j.at("record"), {avoider});
  r.min_rd_m = std::strtod(j.at("min_rd_m").get<std::string>().c_str(), nullptr);
  const std::string mask = j.at("active").get<std::string>();
  active.assign(mask.begin(), mask.end());
  for (char& a : active) a = a == '1';
}

}  // namespace

double RunScore(double min_rd_m, const std::string& outcome) {
  if (outcome != "ok" || std::isnan(min_rd_m)) return -kInf;
  return min_rd_m;
}

sampler::Encounter EstimateRunEncounter(const sampler::CampaignConfig& c, const sampler::ScoredRun& run) {
  return run.has_point ? sampler::EncounterAt(c, run.run, run.point) : sampler::DrawEncounter(c, run.run);
}

EncounterEstimate EstimateCollisionRate(const sampler::CampaignConfig& c, const std::string& avoider,
                                        const sampler::EstimateOptions& options, int threads, const BatchRunner& runner) {
  const auto start = std::chrono::steady_clock::now();
  EncounterEstimate result;
  result.threads = std::max(1, threads);
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  result.aggregate.name = avoider;
  std::vector<EncounterRecord> batch;  // the batch scored last, for `weighted`
  std::uint64_t batch_first = 0;
  // Flies a batch of runs in parallel; `make(i)` builds run first + i's encounter.
  const auto fly = [&](std::uint64_t first, std::uint64_t n, const auto& make) {
    std::vector<sampler::Evaluation> out(n);
    std::vector<EncounterRecord> records(n);
    // Run first + i: its encounter built, flown and scored on its own.
    const auto run = [&](std::size_t i, EncounterRecord& r, std::vector<char>& active) {
      try {
        sampler::Encounter e = make(i);
        e.config.avoider.name = avoider;
        active = sampler::ActiveInSpaceOrder(layout, e.x.active);
        r = RunEncounter(e.config, first + i, 0);
      } catch (const std::exception& ex) {  // building the encounter failed: still an outcome
        r.outcome = "error", r.reason = ex.what();
      }
    };
    if (runner) {
      const std::vector<std::string> texts = runner(n, [&](std::uint64_t i) {
        EncounterRecord r;
        std::vector<char> active;
        run(static_cast<std::size_t>(i), r, active);
        return RunText(r, active, avoider);
      });
      for (std::size_t i = 0; i < n; ++i) {
        std::vector<char> active;
        ParseRunText(texts.at(i), avoider, records[i], active);
        out[i] = {RunScore(records[i].min_rd_m, records[i].outcome), std::move(active)};
      }
    } else {
#pragma omp parallel for schedule(dynamic, 1) num_threads(result.threads)
      for (std::int64_t t = 0; t < static_cast<std::int64_t>(n); ++t) {
        const auto i = static_cast<std::size_t>(t);
        EncounterRecord r;
        std::vector<char> active;
        run(i, r, active);
        out[i] = {RunScore(r.min_rd_m, r.outcome), std::move(active)};
        records[i] = std::move(r);
      }
    }
    // Runs are asked for in order: their outcomes extend the run table.
    if (result.outcomes.size() != first) throw std::logic_error("estimator runs out of order");
    for (const EncounterRecord& r : records) {
      result.outcomes.push_back(r.outcome);
      result.diverged += r.outcome == "diverged";
      result.errors += r.outcome == "error";
      result.simulated_s += r.simulated_s;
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
  problem.weighted = [&](std::uint64_t run, double weight) {
    result.aggregate.Add(batch.at(run - batch_first), c.base.avoider.r_max_mps, weight);
  };
  result.estimate = sampler::RunEstimate(problem, options);
  result.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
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
    if (s.ess >= 0.0) st["effective_sample_size"] = s.ess, st["largest_weight_share"] = s.max_weight_share;
    stages.push_back(st);
  }
  json worst = json::array();
  for (const sampler::ScoredRun& w : e.worst) {
    const sampler::Encounter enc = EstimateRunEncounter(c, w);
    const json config = EncounterConfigJson(
        c, enc, w.run, "run " + std::to_string(w.run) + " of saa estimate (" + e.method + ", " + avoider + "); replay with saa replay FILE",
        avoider);
    worst.push_back({{"run", w.run},
                     {"score", NumberOrNull(w.score)},
                     {"outcome", r.outcomes.at(w.run)},
                     {"log_p", enc.x.log_p},
                     {"x", sampler::ParametersToJson(layout, enc.x)},
                     {"config", config}});
  }
  // The runs that estimate p, as a campaign report aggregates an avoider (weighted for ce).
  const json aggregate = r.aggregate.runs > 0 ? AvoiderAggregateJson(r.aggregate) : json(nullptr);
  json warnings = e.warnings;
  if (r.diverged + r.errors > 0) {
    warnings.push_back(std::to_string(r.diverged) + " diverged and " + std::to_string(r.errors) +
                       " failed run(s), each counted as a collision");
  }
  return {{"schema", "saa.estimate"},
          {"version", 1},
          {"tool_version", ToolVersion()},
          {"tool_commit", ToolCommit()},
          {"method", e.method},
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
          {"seed", options.seed},
          {"threads", r.threads},
          {"wall_time_s", r.wall_time_s},
          {"simulated_s", r.simulated_s},
          {"stages", stages},
          {"aggregate", aggregate},
          {"worst", worst},
          {"plugins", PluginsJson({avoider})},
          {"model", {{"hash", CampaignHash(c)}, {"components", layout.components.size()}, {"config", sampler::CampaignToJson(c)}}}};
}

}  // namespace saa::reports
