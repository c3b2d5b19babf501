#include "reports/estimate.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>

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
  const std::string rd = j.at("min_rd_m").get<std::string>();
  char* end = nullptr;
  r.min_rd_m = std::strtod(rd.c_str(), &end);
  if (rd.empty() || end != rd.c_str() + rd.size()) throw std::invalid_argument("min_rd_m \"" + rd + "\" is not a number");
  const std::string mask = j.at("active").get<std::string>();
  if (mask.find_first_not_of("01") != std::string::npos) throw std::invalid_argument("active \"" + mask + "\" is not a 0/1 mask");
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
                                        const sampler::EstimateOptions& options, const EstimateRunOptions& run) {
  const auto start = std::chrono::steady_clock::now();
  EncounterEstimate result;
  result.threads = std::max(1, run.threads);
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  result.aggregate.name = avoider;
  std::vector<EncounterRecord> batch;  // the batch scored last, for `weighted`
  std::uint64_t batch_first = 0;
  const auto cancelled = [&] { return run.cancel && run.cancel->load(std::memory_order_relaxed); };
  // Flies a batch of runs in parallel, or reads it from the journal; `make(i)` builds run
  // first + i's encounter.
  const auto fly = [&](std::uint64_t first, std::uint64_t n, const auto& make) {
    std::vector<sampler::Evaluation> out(n);
    std::vector<EncounterRecord> records(n);
    // Run first + i: its encounter built, flown and scored on its own.
    const auto fly_one = [&](std::size_t i, EncounterRecord& r, std::vector<char>& active) {
      try {
        sampler::Encounter e = make(i);
        e.config.avoider.name = avoider;
        active = sampler::ActiveInSpaceOrder(layout, e.x.active);
        r = RunEncounter(e.config, first + i, 0);
      } catch (const std::exception& ex) {  // building the encounter failed: still an outcome
        r.encounter = first + i, r.outcome = "error", r.reason = ex.what();
      }
    };
    std::vector<std::string> texts;
    const bool journaled = run.journal && run.journal->Read(first, n, texts);
    if (run.runner) {
      // Every rank calls the runner for every batch; rank 0 hands a journaled batch to all.
      texts = run.runner(
          n,
          [&](std::uint64_t i) {
            EncounterRecord r;
            std::vector<char> active;
            fly_one(static_cast<std::size_t>(i), r, active);
            return RunText(r, active, avoider);
          },
          journaled ? texts : std::vector<std::string>{});
    } else if (!journaled) {
      if (cancelled()) throw EstimateInterrupted();
      // With a journal, every run goes through its text, as a resumed estimate reads it.
      if (run.journal) texts.assign(n, std::string());
      std::uint64_t skipped = 0;
#pragma omp parallel for schedule(dynamic, 1) num_threads(result.threads) reduction(+ : skipped)
      for (std::int64_t t = 0; t < static_cast<std::int64_t>(n); ++t) {
        if (cancelled()) {
          ++skipped;
          continue;
        }
        const auto i = static_cast<std::size_t>(t);
        EncounterRecord r;
        std::vector<char> active;
        fly_one(i, r, active);
        if (run.journal) {
          texts[i] = RunText(r, active, avoider);
        } else {
          out[i] = {RunScore(r.min_rd_m, r.outcome), std::move(active)};
          records[i] = std::move(r);
        }
      }
      if (skipped > 0) throw EstimateInterrupted();  // the batch in flight is dropped
    }
    if (journaled) result.journaled_runs += n;
    if (!texts.empty()) {
      for (std::size_t i = 0; i < n; ++i) {
        std::vector<char> active;
        ParseRunText(texts.at(i), avoider, records[i], active);
        out[i] = {RunScore(records[i].min_rd_m, records[i].outcome), std::move(active)};
      }
      if (run.journal && !journaled) run.journal->Append(first, texts);
    }
    // Runs are asked for in order: their outcomes extend the run table.
    if (result.outcomes.size() != first) throw std::logic_error("estimator runs out of order");
    for (const EncounterRecord& r : records) {
      result.outcomes.push_back(r.outcome);
      result.diverged += r.outcome == "diverged";
      result.errors += r.outcome == "error";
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
  problem.weighted = [&](std::uint64_t k, double weight) {
    result.aggregate.Add(batch.at(k - batch_first), c.base.avoider.r_max_mps, weight);
  };
  result.estimate = sampler::RunEstimate(problem, options);
  result.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

json EstimateJournalHeader(const sampler::CampaignConfig& c, const std::string& avoider, const sampler::EstimateOptions& o) {
  json h = {{"journal", "saa.estimate"},
            {"version", 1},
            {"campaign_hash", CampaignHash(c)},
            {"avoider", avoider},
            {"estimator",
             {{"method", o.method},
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
  // A plugin avoider is known by its name and the SHA-256 of its file, wherever the file lies.
  json plugins = json::array();
  for (json p : PluginsJson({avoider})) {
    p.erase("path");
    plugins.push_back(std::move(p));
  }
  if (!plugins.empty()) h["plugins"] = std::move(plugins);
  return h;
}

void CheckEstimateRunText(const std::string& text, const std::string& avoider, std::uint64_t run) {
  EncounterRecord r;
  std::vector<char> active;
  ParseRunText(text, avoider, r, active);
  if (r.encounter != run)
    throw std::invalid_argument("the record of run " + std::to_string(r.encounter) + ", not of run " + std::to_string(run));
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
