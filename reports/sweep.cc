#include "reports/sweep.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>
#include <limits>
#include <map>
#include <memory>

#include "engine/config.h"
#include "reports/merge.h"
#include "reports/statistics.h"
#include "reports/text.h"
#include "runner/journal.h"
#include "runner/versions.h"

namespace saa::reports {

using engine::InputError;
using json = nlohmann::ordered_json;

namespace {

// A campaign result with nothing flown: the point a stop did not reach.
CampaignResult Unreached(const sampler::CampaignConfig& c, const runner::Shard& shard, int threads) {
  CampaignResult r;
  r.shard = shard, r.threads = threads;
  for (const std::string& name : c.avoiders) {
    AvoiderAggregate a;
    a.name = name;
    a.near_miss_m = c.near_miss_m;
    r.avoiders.push_back(std::move(a));
  }
  return r;
}

const json& At(const json& j, const char* key) {
  static const json kNull;
  return j.is_object() && j.contains(key) ? j.at(key) : kNull;
}

double Number(const json& j) { return j.is_number() ? j.get<double>() : std::numeric_limits<double>::quiet_NaN(); }

json Ratio(std::uint64_t k, std::uint64_t n) { return n ? json(static_cast<double>(k) / static_cast<double>(n)) : json(nullptr); }

// A point's metrics for one avoider, from its entry of the point's campaign report.
json Metrics(const json& e) {
  const std::uint64_t runs = At(e, "runs").get<std::uint64_t>();
  const std::uint64_t counted = At(e, "collisions").get<std::uint64_t>() + At(e, "failed_runs").get<std::uint64_t>();
  const json& iv = At(e, "interventions");
  const std::uint64_t intervened = At(At(e, "velocity_overshoot_mps"), "runs_with_avoid").get<std::uint64_t>();
  const std::uint64_t unnecessary = At(iv, "unnecessary").get<std::uint64_t>();
  const json& rr = At(e, "risk_ratio_vs_none");
  return {{"runs", runs},
          {"collisions", counted},
          {"collision_rate", Ratio(counted, runs)},
          {"collision_rate_ci95", At(e, "collision_rate_ci95")},
          {"risk_ratio", At(rr, "value")},
          {"risk_ratio_ci95", At(rr, "ci95")},
          {"near_misses", At(e, "near_misses")},
          {"near_miss_rate", At(e, "near_miss_rate")},
          {"interventions", intervened},
          {"intervention_rate", Ratio(intervened, runs)},
          {"intervention_rate_ci95", At(iv, "rate_ci95")},
          {"unnecessary_interventions", unnecessary},
          {"unnecessary_intervention_rate", Ratio(unnecessary, runs)},
          {"unnecessary_intervention_rate_ci95", At(iv, "unnecessary_rate_ci95")},
          {"avoid_episodes", At(iv, "mean")},
          {"time_in_avoid_s", At(At(e, "time_in_avoid_s"), "mean")},
          {"time_in_coast_s", At(At(e, "time_in_coast_s"), "mean")},
          {"path_deviation_m", At(At(e, "path_deviation_m"), "mean")},
          {"velocity_overshoot_mps", At(At(e, "velocity_overshoot_mps"), "mean")},
          {"min_rd_p05_m", At(At(e, "min_rd_m"), "p05")}};
}

// A point's metrics for one avoider from its estimate (saa.estimate) and the pilot alone's:
// the rate and its interval, the risk ratio with a log-normal interval from both relative
// errors, and the intervention rate where the estimate's runs are draws of p (weighted or
// not); what an estimate does not measure is null.
json EstimateMetrics(const json& e, const json* none) {
  json m = json::object();
  for (const std::string& name : sampler::SweepMetricNames()) m[name] = nullptr;
  const double p = Number(At(e, "p")), re = Number(At(e, "relative_error"));
  m["runs"] = At(e, "runs");
  m["collisions"] = At(e, "failures");
  m["collision_rate"] = At(e, "p");
  m["collision_rate_ci95"] = At(e, "ci95");
  m["relative_error"] = At(e, "relative_error");
  m["risk_ratio_ci95"] = nullptr;
  if (none) {
    const double p0 = Number(At(*none, "p")), re0 = Number(At(*none, "relative_error"));
    if (p0 > 0.0 && std::isfinite(p)) {
      const double rr = p / p0, s = std::sqrt(re * re + re0 * re0);
      m["risk_ratio"] = rr;
      if (rr > 0.0 && std::isfinite(s))
        m["risk_ratio_ci95"] = {rr * std::exp(-1.959963984540054 * s), rr * std::exp(1.959963984540054 * s)};
    }
  }
  const json& agg = At(e, "aggregate");
  if (agg.is_object() && At(agg, "runs").is_number() && At(agg, "runs").get<std::uint64_t>() > 0) {
    const json& w = At(agg, "weighted");
    m["intervention_rate"] = w.is_object() ? At(At(w, "velocity_overshoot_mps"), "p_avoid")
                                           : Ratio(At(At(agg, "velocity_overshoot_mps"), "runs_with_avoid").get<std::uint64_t>(),
                                                   At(agg, "runs").get<std::uint64_t>());
  }
  for (const char* key : {"near_misses", "interventions", "unnecessary_interventions"}) m[key] = nullptr;
  for (const char* key : {"intervention_rate_ci95", "unnecessary_intervention_rate_ci95"}) m[key] = nullptr;
  return m;
}

// The encounters that count as collisions in an entry: collided and failed, in order.
std::vector<std::uint64_t> Counted(const json& e) {
  const auto list = [&](const char* key) { return At(e, key).get<std::vector<std::uint64_t>>(); };
  const std::vector<std::uint64_t> a = list("collided_encounters"), b = list("failed_encounters");
  std::vector<std::uint64_t> out;
  std::set_union(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out));
  return out;
}

// Neighbouring points along each axis: on a grid, points equal in every other axis and one
// step apart in this one; in a Latin hypercube, consecutive points in the order of the axis's
// values. Each pair as (axis, from, to).
std::vector<std::tuple<std::size_t, std::size_t, std::size_t>> Neighbours(const json& points, std::size_t n_axes) {
  std::vector<std::tuple<std::size_t, std::size_t, std::size_t>> out;
  const bool grid = !points.empty() && points[0].at("grid").is_array();
  if (grid) {
    std::map<std::vector<std::size_t>, std::size_t> at;
    for (std::size_t i = 0; i < points.size(); ++i) at[points[i].at("grid").get<std::vector<std::size_t>>()] = i;
    for (std::size_t a = 0; a < n_axes; ++a) {
      for (std::size_t i = 0; i < points.size(); ++i) {
        std::vector<std::size_t> g = points[i].at("grid").get<std::vector<std::size_t>>();
        ++g[a];
        if (const auto it = at.find(g); it != at.end()) out.emplace_back(a, i, it->second);
      }
    }
    return out;
  }
  for (std::size_t a = 0; a < n_axes; ++a) {
    std::vector<std::size_t> order(points.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    const auto value = [&](std::size_t i) { return points[i].at("overrides")[a].at("value"); };
    std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return value(x) < value(y); });
    for (std::size_t k = 1; k < order.size(); ++k) {
      if (value(order[k - 1]) != value(order[k])) out.emplace_back(a, order[k - 1], order[k]);
    }
  }
  return out;
}

// The document from its parts: `head` (identity and the sweep), each point's head (index,
// values, grid, overrides) and each point's campaign report. What a run and a merge share.
json SweepDocument(json head, const std::vector<json>& point_heads, const std::vector<json>& reports,
                   const std::vector<json>& estimates = {}) {
  const json sweep = head.at("sweep");  // a copy: head grows below (an ordered_map moves its values)
  const std::vector<std::string> avoiders = sweep.at("avoiders").get<std::vector<std::string>>();
  const std::size_t n_axes = sweep.at("axes").size();
  json points = json::array();
  std::uint64_t runs = 0, encounters = 0;
  bool complete = true;
  for (std::size_t i = 0; i < point_heads.size(); ++i) {
    json p = point_heads[i];
    json metrics = json::object();
    if (!estimates.empty()) {  // an estimate sweep: each avoider's estimate in place of a campaign
      const json& e = estimates[i];
      p["campaign_hash"] = e.at("none").at("model").at("hash");
      p["encounters"] = nullptr;
      p["complete"] = true;
      for (const std::string& a : avoiders) {
        metrics[a] = EstimateMetrics(e.at(a), a == "none" ? nullptr : &e.at("none"));
        runs += metrics[a]["runs"].get<std::uint64_t>();
      }
      p["metrics"] = metrics;
      p["report"] = nullptr;
      p["estimates"] = e;
      points.push_back(std::move(p));
      continue;
    }
    const json& report = reports[i];
    p["campaign_hash"] = report.at("campaign_hash");
    p["encounters"] = report.at("encounters");
    p["complete"] = report.at("complete");
    for (const std::string& a : avoiders) {
      metrics[a] = Metrics(report.at("avoiders").at(a));
      runs += metrics[a]["runs"].get<std::uint64_t>();
    }
    p["metrics"] = metrics;
    p["report"] = report;
    encounters += report.at("encounters").get<std::uint64_t>();
    complete = complete && report.at("complete").get<bool>();
    points.push_back(std::move(p));
  }
  head["points_count"] = points.size();
  head["encounters_flown"] = encounters;  // summed over points
  head["runs"] = runs;
  head["complete"] = complete;
  // The paired test between neighbours: the same encounters, so only the discordant ones count.
  json comparisons = json::array();
  for (const auto& [a, from, to] : Neighbours(points, n_axes)) {
    if (!estimates.empty()) break;  // an estimate keeps no per-encounter collisions to pair
    const json &rf = points[from]["report"], &rt = points[to]["report"];
    if (rf.at("covered_ranges") != rt.at("covered_ranges")) continue;  // not the same encounters (a partial run)
    for (const std::string& name : avoiders) {
      const std::vector<std::uint64_t> x = Counted(rf.at("avoiders").at(name)), y = Counted(rt.at("avoiders").at(name));
      std::vector<std::uint64_t> only_from, only_to;
      std::set_difference(x.begin(), x.end(), y.begin(), y.end(), std::back_inserter(only_from));
      std::set_difference(y.begin(), y.end(), x.begin(), x.end(), std::back_inserter(only_to));
      comparisons.push_back({{"axis", sweep.at("axes")[a].at("name")},
                             {"from", from},
                             {"to", to},
                             {"avoider", name},
                             {"collisions_from", x.size()},
                             {"collisions_to", y.size()},
                             {"only_from", only_from.size()},
                             {"only_to", only_to.size()},
                             {"mcnemar_p", McNemarExactP(only_from.size(), only_to.size())}});
    }
  }
  // The Pareto front of each avoider but the pilot alone, over the points.
  const std::string px = sweep.at("pareto").at("x"), py = sweep.at("pareto").at("y");
  json fronts = json::object();
  for (const std::string& name : avoiders) {
    if (name == "none") continue;
    std::vector<std::pair<double, double>> xy;
    for (const json& p : points) xy.emplace_back(Number(p["metrics"][name][px]), Number(p["metrics"][name][py]));
    fronts[name] = ParetoFront(xy);
  }
  head["points"] = std::move(points);
  head["comparisons"] = std::move(comparisons);
  head["pareto"] = {{"x", px}, {"y", py}, {"front", fronts}};
  return head;
}

json PointHead(const sampler::SweepConfig& s, std::size_t i) {
  json values = json::object();
  for (std::size_t a = 0; a < s.axes.size(); ++a) values[s.axes[a].name] = s.points[i].values[a];
  return {{"index", i},
          {"values", values},
          {"grid", s.points[i].grid.empty() ? json(nullptr) : json(s.points[i].grid)},
          {"overrides", sampler::PointOverrides(s, i)}};
}

}  // namespace

SweepResult RunSweep(const sampler::SweepConfig& s, const SweepOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  SweepResult r;
  r.threads = std::max(1, o.fly.threads);
  r.shard = o.fly.shard;
  std::vector<const sampler::CampaignConfig*> configs;
  for (const sampler::SweepPoint& p : s.points) configs.push_back(&p.campaign);
  // Opened before any work: a journal that is not this sweep's, or cannot be written, fails now.
  std::unique_ptr<runner::SweepJournal> journal;
  if (!o.fly.journal.empty()) {
    journal = std::make_unique<runner::SweepJournal>(o.fly.journal, runner::SweepHash(s), configs, o.fly.resume,
                                                     o.fly.allow_other_build);
    r.builds = journal->mixed_builds();
    r.resumed_blocks = journal->journaled_blocks();
    if (o.fly.warn) {
      for (const std::string& w : journal->warnings()) o.fly.warn(w);
    }
  }
  std::uint64_t total = 0, before = 0;
  for (const sampler::SweepPoint& p : s.points) total += runner::ShardEncounters(p.campaign, r.shard);
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    const sampler::CampaignConfig& c = s.points[i].campaign;
    if (r.interrupted) {
      r.points.push_back(Unreached(c, r.shard, r.threads));
      continue;
    }
    RunOptions ro;
    static_cast<runner::FlyOptions&>(ro) = o.fly;
    ro.journal.clear();
    ro.resume = false;
    ro.blocks = journal ? &journal->Point(i) : nullptr;
    ro.warn = nullptr;  // the sweep's journal said what it had to
    ro.progress = [&](std::uint64_t done, std::uint64_t) {
      if (o.fly.progress) o.fly.progress(before + done, total);
    };
    if (o.keep) ro.keep = [&o, i](const runner::EncounterRecord& rec) { o.keep(i, rec); };
    if (o.before_point) o.before_point(i, c);
    r.points.push_back(RunCampaign(c, ro));
    if (o.after_point) o.after_point(i, c);
    before += runner::ShardEncounters(c, r.shard);
    r.interrupted = r.points.back().interrupted;
  }
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

namespace {

json Head(const sampler::SweepConfig& s, bool interrupted, int threads, double wall_time_s) {
  const sampler::CampaignConfig& base = s.points.front().campaign;
  return {{"schema", "saa.sweep"},
          {"version", 1},
          {"tool_version", runner::ToolVersion()},
          {"tool_commit", runner::ToolCommit()},
          {"sweep_hash", runner::SweepHash(s)},
          {"seed", base.seed},
          {"first_encounter", base.first},
          {"encounters_requested", base.encounters},
          {"interrupted", interrupted},
          {"threads", threads},
          {"wall_time_s", wall_time_s},
          {"sweep", sampler::SweepToJson(s)},
          {"plugins", runner::PluginsJson(base.avoiders)}};
}

}  // namespace

SweepEstimates EstimateSweep(const sampler::SweepConfig& s, const sampler::EstimateOptions& options,
                             const EstimateRunOptions& run,
                             const std::function<void(std::size_t, const std::string&)>& starting) {
  const auto start = std::chrono::steady_clock::now();
  SweepEstimates r;
  r.threads = std::max(1, run.threads);
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    std::vector<EncounterEstimate> point;
    for (const std::string& avoider : s.points[i].campaign.avoiders) {
      if (starting) starting(i, avoider);
      point.push_back(EstimateCollisionRate(s.points[i].campaign, avoider, options, run));
    }
    r.points.push_back(std::move(point));
  }
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

json SweepEstimateReportJson(const sampler::SweepConfig& s, const sampler::EstimateOptions& options, const SweepEstimates& r) {
  json head = Head(s, false, r.threads, r.wall_time_s);
  head["estimate"] = {{"method", std::string(sampler::ToString(options.method))},
                      {"relative_error", options.relative_error},
                      {"max_runs", options.max_runs}};
  std::vector<json> heads, estimates;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    heads.push_back(PointHead(s, i));
    json e = json::object();
    for (std::size_t a = 0; a < r.points[i].size(); ++a) {
      const std::string& name = s.points[i].campaign.avoiders[a];
      e[name] = EstimateReportJson(s.points[i].campaign, name, options, r.points[i][a]);
    }
    estimates.push_back(std::move(e));
  }
  return SweepDocument(std::move(head), heads, {}, estimates);
}

json SweepReportJson(const sampler::SweepConfig& s, const SweepResult& r) {
  json head = Head(s, r.interrupted, r.threads, r.wall_time_s);
  if (!r.builds.empty()) head["builds"] = runner::BuildsJson(r.builds);
  if (!r.shard.whole()) {
    head["shard"] = {
        {"index", r.shard.index}, {"count", r.shard.count}, {"layout", r.shard.contiguous ? "contiguous" : "interleaved"}};
  }
  std::vector<json> heads, reports;
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    heads.push_back(PointHead(s, i));
    reports.push_back(CampaignReportJson(s.points[i].campaign, r.points[i]));
  }
  return SweepDocument(std::move(head), heads, reports);
}

std::vector<std::size_t> ParetoFront(const std::vector<std::pair<double, double>>& xy) {
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < xy.size(); ++i) {
    if (std::isfinite(xy[i].first) && std::isfinite(xy[i].second)) order.push_back(i);
  }
  // By x, then y: a point is on the front when its y is below every y before it, or equal to
  // the best y with an equal x (an equal point).
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return xy[a] < xy[b]; });
  std::vector<std::size_t> front;
  double best_y = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < order.size(); ++k) {
    const double y = xy[order[k]].second;
    const bool equal_to_last = !front.empty() && xy[front.back()] == xy[order[k]];
    if (y < best_y || equal_to_last) {
      front.push_back(order[k]);
      best_y = std::min(best_y, y);
    }
  }
  return front;
}

bool IsSweepDocument(const nlohmann::json& j) { return j.is_object() && j.contains("schema") && j["schema"] == "saa.sweep"; }

json MergeSweeps(const std::vector<std::string>& paths, bool allow_partial) {
  if (paths.empty()) throw InputError("merge: give the sweep parts to merge");
  std::vector<ReportPart> parts;
  for (const std::string& path : paths) {
    parts.push_back(ReadReportPart(path));
    const json& d = parts.back().report;
    if (!IsSweepDocument(nlohmann::json(d)) || !d.contains("points") || !d["points"].is_array() || !d.contains("sweep")) {
      throw InputError(path + ": not a saa sweep report (\"schema\": \"saa.sweep\" with its points)");
    }
  }
  const json& head = parts.front().report;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    for (const char* key :
         {"version", "tool_version", "tool_commit", "sweep_hash", "seed", "first_encounter", "encounters_requested"}) {
      if (head.value(key, json()) != parts[i].report.value(key, json())) {
        throw InputError(parts[i].where + ": not a part of the sweep of " + parts.front().where + ": their " + key +
                         "s differ (" + head.value(key, json()).dump() + " vs " + parts[i].report.value(key, json()).dump() +
                         ")");
      }
    }
    if (head["points"].size() != parts[i].report["points"].size()) {
      throw InputError(parts[i].where + ": holds " + std::to_string(parts[i].report["points"].size()) + " points where " +
                       parts.front().where + " holds " + std::to_string(head["points"].size()));
    }
  }
  std::vector<json> heads, reports;
  for (std::size_t p = 0; p < head["points"].size(); ++p) {
    std::vector<ReportPart> point_parts;
    for (const ReportPart& part : parts) {
      const json& point = part.report["points"][p];
      if (!point.is_object() || !point.contains("report")) {
        throw InputError(part.where + ": /points/" + std::to_string(p) + ": not a sweep point (an object with its report)");
      }
      point_parts.push_back({part.where + ": /points/" + std::to_string(p) + "/report", point["report"]});
    }
    try {
      reports.push_back(MergeReportParts(point_parts, allow_partial).report);
    } catch (const InputError& e) {
      throw InputError(std::string(e.what()) + " (point " + std::to_string(p) + " of the sweep)");
    }
    json h = head["points"][p];
    for (const char* derived : {"campaign_hash", "encounters", "complete", "metrics", "report"}) h.erase(derived);
    heads.push_back(std::move(h));
  }
  json merged = head;
  for (const char* derived :
       {"points", "comparisons", "pareto", "points_count", "encounters_flown", "runs", "complete", "shard"}) {
    merged.erase(derived);
  }
  bool interrupted = false;
  int threads = 0;
  double wall = 0.0;
  for (const ReportPart& part : parts) {
    interrupted = interrupted || part.report.value("interrupted", false);
    threads = std::max(threads, part.report.value("threads", 0));
    wall += part.report.value("wall_time_s", 0.0);
  }
  merged["threads"] = threads;
  merged["wall_time_s"] = wall;  // what the sweep cost: every part's time
  json doc = SweepDocument(std::move(merged), heads, reports);
  doc["interrupted"] = interrupted && !doc["complete"].get<bool>();
  return doc;
}

std::string SweepSummaryTable(const json& doc) {
  const json& sweep = doc.at("sweep");
  const json& front = doc.at("pareto").at("front");
  std::string axes;
  for (const json& a : sweep.at("axes")) axes += Format(" %12.12s", a.at("name").get<std::string>().c_str());
  std::string out = Format("%5s%s %-14s %9s %15s %11s %11s %9s %8s\n", "point", axes.c_str(), "avoider", "coll", "risk ratio",
                           "interv", "unneeded", "dev (m)", "pareto");
  const auto rate = [](const json& v) { return v.is_number() ? Format("%.4f", v.get<double>()) : std::string("-"); };
  for (const json& p : doc.at("points")) {
    std::string values;
    for (const json& a : sweep.at("axes")) {
      const json& v = p.at("values").at(a.at("name").get<std::string>());
      values += Format(" %12.12s", v.is_number_float() ? Format("%.4g", v.get<double>()).c_str() : v.dump().c_str());
    }
    for (const auto& [name, m] : p.at("metrics").items()) {
      const bool on_front =
          front.contains(name) && std::find(front[name].begin(), front[name].end(), p.at("index")) != front[name].end();
      const json& rr = m.at("risk_ratio");
      out += Format("%5llu%s %-14s %9s %15s %11s %11s %9s %8s\n",
                    static_cast<unsigned long long>(p.at("index").get<std::uint64_t>()), values.c_str(), name.c_str(),
                    rate(m.at("collision_rate")).c_str(), rr.is_number() ? Format("%.3f", rr.get<double>()).c_str() : "-",
                    rate(m.at("intervention_rate")).c_str(), rate(m.at("unnecessary_intervention_rate")).c_str(),
                    m.at("path_deviation_m").is_number() ? Format("%.2f", m.at("path_deviation_m").get<double>()).c_str() : "-",
                    on_front ? "*" : "");
    }
  }
  return out;
}

}  // namespace saa::reports
