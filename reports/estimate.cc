#include "reports/estimate.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "engine/config.h"
#include "reports/campaign.h"
#include "reports/replay.h"
#include "reports/versions.h"

namespace saa::reports {

using json = nlohmann::ordered_json;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// The model's coordinates in the estimator's order: continuous first, then discrete.
sampler::Space SpaceOf(const sampler::Layout& layout) {
  sampler::Space s;
  s.continuous = static_cast<int>(layout.continuous.size());
  for (int i : layout.discrete) s.discrete.push_back(layout.components[static_cast<std::size_t>(i)].prior);
  return s;
}

std::vector<char> ActiveInSpaceOrder(const sampler::Layout& layout, const std::vector<char>& active) {
  std::vector<char> out;
  for (int i : layout.continuous) out.push_back(active[static_cast<std::size_t>(i)]);
  for (int i : layout.discrete) out.push_back(active[static_cast<std::size_t>(i)]);
  return out;
}

// Smallest value whose weighted CDF (Σ w 1{v ≤ a} / n) reaches q; NaN when it never does.
double WeightedQuantile(std::vector<std::pair<double, double>> vw, double n, double q) {
  std::sort(vw.begin(), vw.end());
  double acc = 0.0;
  for (const auto& [v, w] : vw) {
    acc += w / n;
    if (acc >= q) return v;
  }
  return std::numeric_limits<double>::quiet_NaN();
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
                                        const sampler::EstimateOptions& options, int threads) {
  const auto start = std::chrono::steady_clock::now();
  EncounterEstimate result;
  result.threads = std::max(1, threads);
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  // Flies a batch of runs in parallel; `make(i)` builds run first + i's encounter.
  const auto fly = [&](std::uint64_t first, std::uint64_t n, const auto& make) {
    std::vector<sampler::Evaluation> out(n);
    std::vector<RunSummary> summaries(n);
    std::vector<double> simulated(n, 0.0);
    std::string failure;
#pragma omp parallel for schedule(dynamic, 1) num_threads(result.threads)
    for (std::int64_t t = 0; t < static_cast<std::int64_t>(n); ++t) {
      const auto i = static_cast<std::size_t>(t);
      EncounterRecord r;
      std::vector<char> active;
      try {
        sampler::Encounter e = make(i);
        e.config.avoider.name = avoider;
        active = ActiveInSpaceOrder(layout, e.x.active);
        r = RunEncounter(e.config, first + i, 0);
      } catch (const std::exception& ex) {  // building the encounter failed: still an outcome
        r.outcome = "error", r.reason = ex.what();
      }
      out[i] = {RunScore(r.min_rd_m, r.outcome), std::move(active)};
      summaries[i] = {r.min_rd_m, r.max_speed_in_avoid_mps, r.outcome == "ok" ? 'o' : r.outcome == "diverged" ? 'd' : 'e'};
      simulated[i] = r.simulated_s;
    }
    // Runs are asked for in order: the summaries extend the run table.
    if (result.runs.size() != first) throw std::logic_error("estimator runs out of order");
    for (std::size_t i = 0; i < n; ++i) {
      result.runs.push_back(summaries[i]);
      result.diverged += summaries[i].outcome == 'd';
      result.errors += summaries[i].outcome == 'e';
      result.simulated_s += simulated[i];
    }
    return out;
  };
  sampler::Problem problem;
  problem.space = SpaceOf(layout);
  problem.score = [&](const std::vector<sampler::StandardPoint>& points, std::uint64_t first) {
    return fly(first, points.size(), [&](std::size_t i) { return sampler::EncounterAt(c, first + i, points[i]); });
  };
  problem.score_prior = [&](std::uint64_t first, std::uint64_t n) {
    return fly(first, n, [&](std::size_t i) { return sampler::DrawEncounter(c, first + i); });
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
    const RunSummary& s = r.runs.at(w.run);
    json config = {{"description", "run " + std::to_string(w.run) + " of saa estimate (" + e.method + ", " + avoider +
                                       "); replay with saa replay FILE"}};
    config["encounter_model"] = {{"campaign_hash", CampaignHash(c)}, {"seed", c.seed}, {"encounter", w.run},
                                 {"log_p", enc.x.log_p}, {"x", sampler::ParametersToJson(layout, enc.x)}};
    engine::Config flown = enc.config;
    flown.avoider.name = avoider;
    const json sections = engine::ConfigToJson(flown);  // outlives the loop
    for (const auto& [key, value] : sections.items()) config[key] = value;
    worst.push_back({{"run", w.run},
                     {"score", NumberOrNull(w.score)},
                     {"outcome", s.outcome == 'o' ? "ok" : s.outcome == 'd' ? "diverged" : "error"},
                     {"log_p", enc.x.log_p},
                     {"x", sampler::ParametersToJson(layout, enc.x)},
                     {"config", config}});
  }
  json weighted = nullptr;
  if (!e.weights.empty()) {
    // The nominal model's distributions from the weighted runs: each run counts w/n, so sums
    // estimate probabilities under p (totals near 1; importance sampling is sharpest in the tail).
    const double n = static_cast<double>(e.weights.size());
    std::vector<std::pair<double, double>> rd, over;
    double total = 0.0, avoid = 0.0;
    Histogram bins{-5.0, 0.05, 1000};
    std::vector<double> mass(bins.counts.size(), 0.0);
    double under = 0.0, beyond = 0.0;
    for (std::size_t i = 0; i < e.weights.size(); ++i) {
      const double w = e.weights[i];
      const RunSummary& s = r.runs.at(e.weighted_runs[i]);
      total += w;
      rd.emplace_back(e.scores[i], w);
      const double pos = (e.scores[i] - bins.lo) / bins.width;
      if (pos < 0.0) {
        under += w / n;
      } else if (pos >= static_cast<double>(mass.size())) {
        beyond += w / n;
      } else {
        mass[static_cast<std::size_t>(pos)] += w / n;
      }
      if (std::isfinite(s.max_speed_in_avoid_mps)) {
        avoid += w;
        over.emplace_back(s.max_speed_in_avoid_mps - c.base.avoider.r_max_mps, w);
      }
    }
    json below = json::object();
    for (double a : {0.0, 0.25, 0.5, 1.0, 2.0}) {
      double p = 0.0;
      for (const auto& [v, w] : rd) p += v < a ? w / n : 0.0;
      char key[32];
      std::snprintf(key, sizeof key, "%g", a);
      below[key] = p;
    }
    weighted = {{"runs", e.weights.size()},
                {"weight_total", total / n},
                {"min_rd_m",
                 {{"p_below", below},
                  {"p01", NumberOrNull(WeightedQuantile(rd, n, 0.01))},
                  {"p05", NumberOrNull(WeightedQuantile(rd, n, 0.05))},
                  {"p50", NumberOrNull(WeightedQuantile(rd, n, 0.50))},
                  {"histogram", {{"lo", bins.lo}, {"width", bins.width}, {"mass", mass}, {"underflow", under}, {"overflow", beyond}}}}},
                {"velocity_overshoot_mps",
                 {{"runs_with_avoid", over.size()},
                  {"p_avoid", avoid / n},
                  {"p95_given_avoid", NumberOrNull(avoid > 0 ? WeightedQuantile(over, avoid, 0.95) : NAN)}}}};
  }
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
          {"reliable", e.warnings.empty()},
          {"warnings", warnings},
          {"seed", options.seed},
          {"threads", r.threads},
          {"wall_time_s", r.wall_time_s},
          {"simulated_s", r.simulated_s},
          {"stages", stages},
          {"weighted", weighted},
          {"worst", worst},
          {"model", {{"hash", CampaignHash(c)}, {"components", layout.components.size()}, {"config", sampler::CampaignToJson(c)}}}};
}

}  // namespace saa::reports
