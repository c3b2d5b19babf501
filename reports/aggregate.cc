#include "reports/aggregate.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>

namespace saa::reports {

using json = nlohmann::ordered_json;
using runner::EncounterRecord;
using runner::NumberOrNull;
using runner::Outcome;

void AvoiderAggregate::Add(const EncounterRecord& r, double r_max_mps, double weight) {
  ++runs;
  weighted = weighted || weight != 1.0;
  weight_sum.Add(weight);
  if (r.outcome == Outcome::kDiverged) ++diverged;
  if (r.CountsAsCollision()) collision_weight.Add(weight);
  if (r.CountsAsCollision() && !r.collision) ++failed, failed_encounters.push_back(r.encounter);
  const bool near_miss = !r.CountsAsCollision() && r.min_rd_m >= 0.0 && r.min_rd_m < near_miss_m;
  failures.Add(r, r.CountsAsCollision(), near_miss, weight);
  if (r.outcome == Outcome::kError) {
    ++errors;
    return;  // no flight metrics
  }
  if (r.collision) ++collisions, collided_encounters.push_back(r.encounter);
  if (near_miss) ++near_misses, near_miss_weight.Add(weight);
  if (std::isfinite(r.min_rd_m)) {
    min_rd_sum_m.Add(r.min_rd_m), min_rd_weighted_sum_m.Add(weight * r.min_rd_m);
    min_rd_m.Add(r.min_rd_m, weight);
  }
  if (std::isfinite(r.max_speed_in_avoid_mps)) {
    const double over = r.max_speed_in_avoid_mps - r_max_mps;
    ++avoid_runs;
    avoid_weight.Add(weight);
    overshoot_sum_mps.Add(over);
    overshoot_weighted_sum_mps.Add(weight * over);
    overshoot_max_mps = std::max(overshoot_max_mps, over);
    overshoot_mps.Add(over, weight);
  }
  if (std::isfinite(r.time_in_avoid_s)) time_in_avoid_sum_s.Add(r.time_in_avoid_s);
  if (std::isfinite(r.time_in_coast_s)) time_in_coast_sum_s.Add(r.time_in_coast_s);
  if (std::isfinite(r.path_deviation_m)) {
    path_deviation_sum_m.Add(r.path_deviation_m);
    path_deviation_m.Add(r.path_deviation_m, weight);
    path_deviation_max_m = std::max(path_deviation_max_m, r.path_deviation_m);
  }
  interventions_sum += static_cast<std::uint64_t>(r.interventions);
  if (r.solves > 0) solve_time_us.Add(r.solve_time_mean_us);
  solve_time_max_us = std::max(solve_time_max_us, r.solve_time_max_us);
  solver_failures += static_cast<std::uint64_t>(r.solver_failures);
  solver_stopped += static_cast<std::uint64_t>(r.solver_stopped);
  for (const auto& [status, count] : r.solver_statuses) solver_statuses[status] += static_cast<std::uint64_t>(count);
  if (std::isfinite(r.simulated_s)) simulated_s.Add(r.simulated_s);
}

void AvoiderAggregate::AddPilotComparison(const EncounterRecord& r, const EncounterRecord& pilot_alone, double weight) {
  const bool pilot_clear = !pilot_alone.CountsAsCollision() && pilot_alone.min_rd_m >= near_miss_m;
  if (r.outcome != Outcome::kError && r.interventions > 0 && pilot_clear) ++unnecessary, unnecessary_weight.Add(weight);
}

void AvoiderAggregate::Merge(const AvoiderAggregate& o) {
  if (o.near_miss_m != near_miss_m) throw std::invalid_argument("aggregates with other near-miss margins do not merge");
  runs += o.runs, collisions += o.collisions, diverged += o.diverged, errors += o.errors, failed += o.failed;
  near_misses += o.near_misses;
  induced += o.induced, resolved += o.resolved;
  min_rd_sum_m.Add(o.min_rd_sum_m);
  min_rd_m.Merge(o.min_rd_m);
  avoid_runs += o.avoid_runs;
  overshoot_sum_mps.Add(o.overshoot_sum_mps);
  overshoot_max_mps = std::max(overshoot_max_mps, o.overshoot_max_mps);
  overshoot_mps.Merge(o.overshoot_mps);
  time_in_avoid_sum_s.Add(o.time_in_avoid_sum_s);
  time_in_coast_sum_s.Add(o.time_in_coast_sum_s);
  interventions_sum += o.interventions_sum;
  unnecessary += o.unnecessary;
  unnecessary_weight.Add(o.unnecessary_weight);
  path_deviation_sum_m.Add(o.path_deviation_sum_m);
  path_deviation_m.Merge(o.path_deviation_m);
  path_deviation_max_m = std::max(path_deviation_max_m, o.path_deviation_max_m);
  solve_time_us.Merge(o.solve_time_us);
  solve_time_max_us = std::max(solve_time_max_us, o.solve_time_max_us);
  solver_failures += o.solver_failures, solver_stopped += o.solver_stopped;
  for (const auto& [status, count] : o.solver_statuses) solver_statuses[status] += count;
  const auto merge = [](std::vector<std::uint64_t>& mine, const std::vector<std::uint64_t>& theirs) {
    std::vector<std::uint64_t> both;
    both.reserve(mine.size() + theirs.size());
    std::merge(mine.begin(), mine.end(), theirs.begin(), theirs.end(), std::back_inserter(both));
    mine = std::move(both);
  };
  merge(collided_encounters, o.collided_encounters);
  merge(failed_encounters, o.failed_encounters);
  simulated_s.Add(o.simulated_s);
  weighted = weighted || o.weighted;
  weight_sum.Add(o.weight_sum), collision_weight.Add(o.collision_weight), min_rd_weighted_sum_m.Add(o.min_rd_weighted_sum_m);
  avoid_weight.Add(o.avoid_weight), overshoot_weighted_sum_mps.Add(o.overshoot_weighted_sum_mps);
  near_miss_weight.Add(o.near_miss_weight);
  failures.Merge(o.failures);
  sensitivity.Merge(o.sensitivity);
}

json AvoiderAggregateJson(const AvoiderAggregate& a) {
  const std::uint64_t n = a.runs - a.errors;  // flights with metrics
  // Failed runs count as collisions: over every run, never left out of the denominator.
  const Interval wilson = WilsonInterval(a.counted(), a.runs), near = WilsonInterval(a.near_misses, a.runs);
  const Interval intervened = WilsonInterval(a.avoid_runs, a.runs), unnecessary = WilsonInterval(a.unnecessary, a.runs);
  json entry = {
      {"runs", a.runs},
      {"collisions", a.collisions},
      {"failed_runs", a.failed},
      {"collision_rate", a.runs ? json(static_cast<double>(a.counted()) / static_cast<double>(a.runs)) : json(nullptr)},
      {"collision_rate_ci95", {wilson.lo, wilson.hi}},
      {"collision_rate_upper95", ClopperPearsonUpper(a.counted(), a.runs, 0.95)},
      {"near_miss_m", a.near_miss_m},
      {"near_misses", a.near_misses},
      {"near_miss_rate", a.runs ? json(static_cast<double>(a.near_misses) / static_cast<double>(a.runs)) : json(nullptr)},
      {"near_miss_rate_ci95", {near.lo, near.hi}},
      {"min_rd_m",
       {{"mean", a.min_rd_m.total() ? json(a.min_rd_sum_m.Value() / static_cast<double>(a.min_rd_m.total())) : json(nullptr)},
        {"p01", NumberOrNull(a.min_rd_m.Quantile(0.01))},
        {"p05", NumberOrNull(a.min_rd_m.Quantile(0.05))},
        {"p50", NumberOrNull(a.min_rd_m.Quantile(0.50))},
        {"p95", NumberOrNull(a.min_rd_m.Quantile(0.95))},
        {"histogram", a.min_rd_m.ToJson()}}},
      {"velocity_overshoot_mps",
       {{"runs_with_avoid", a.avoid_runs},
        {"mean", a.avoid_runs ? json(a.overshoot_sum_mps.Value() / static_cast<double>(a.avoid_runs)) : json(nullptr)},
        {"p95", NumberOrNull(a.overshoot_mps.Quantile(0.95))},
        {"max", a.avoid_runs ? json(a.overshoot_max_mps) : json(nullptr)},
        {"histogram", a.overshoot_mps.ToJson()}}},
      {"time_in_avoid_s", {{"mean", n ? json(a.time_in_avoid_sum_s.Value() / static_cast<double>(n)) : json(nullptr)}}},
      {"time_in_coast_s", {{"mean", n ? json(a.time_in_coast_sum_s.Value() / static_cast<double>(n)) : json(nullptr)}}},
      {"interventions",
       {{"mean", n ? json(static_cast<double>(a.interventions_sum) / static_cast<double>(n)) : json(nullptr)},
        {"rate", a.runs ? json(static_cast<double>(a.avoid_runs) / static_cast<double>(a.runs)) : json(nullptr)},
        {"rate_ci95", {intervened.lo, intervened.hi}},
        {"unnecessary", a.unnecessary},
        {"unnecessary_rate", a.runs ? json(static_cast<double>(a.unnecessary) / static_cast<double>(a.runs)) : json(nullptr)},
        {"unnecessary_rate_ci95", {unnecessary.lo, unnecessary.hi}}}},
      {"path_deviation_m",
       {{"mean", a.path_deviation_m.total()
                     ? json(a.path_deviation_sum_m.Value() / static_cast<double>(a.path_deviation_m.total()))
                     : json(nullptr)},
        {"p95", NumberOrNull(a.path_deviation_m.Quantile(0.95))},
        {"max", a.path_deviation_m.total() ? json(a.path_deviation_max_m) : json(nullptr)},
        {"histogram", a.path_deviation_m.ToJson()}}},
      {"solve_time_us",
       {{"p50", NumberOrNull(a.solve_time_us.Quantile(0.50))},
        {"p99", NumberOrNull(a.solve_time_us.Quantile(0.99))},
        {"max", a.solve_time_max_us},
        {"histogram", a.solve_time_us.ToJson()}}},
      {"solver_failures", a.solver_failures},
      {"solver_stopped", a.solver_stopped},
      {"solver_statuses", a.solver_statuses},
      {"diverged", a.diverged},
      {"errors", a.errors},
      {"collided_encounters", a.collided_encounters},
      {"failed_encounters", a.failed_encounters},
      // Exact sums (canonical expansions: their sum is the exact total) for merging reports.
      {"sums",
       {{"min_rd_m", a.min_rd_sum_m.Canonical()},
        {"velocity_overshoot_mps", a.overshoot_sum_mps.Canonical()},
        {"time_in_avoid_s", a.time_in_avoid_sum_s.Canonical()},
        {"time_in_coast_s", a.time_in_coast_sum_s.Canonical()},
        {"path_deviation_m", a.path_deviation_sum_m.Canonical()},
        {"interventions", a.interventions_sum},
        {"simulated_s", a.simulated_s.Canonical()}}},
  };
  AddFailuresJson(a.failures, a.runs, a.counted(), a.weighted, entry);
  entry["sensitivity"] = SensitivityJson(a.sensitivity);
  if (a.weighted) {
    // Each run counts weight / runs: sums estimate expectations under p (unbiasedly; the total
    // weight is near 1, not exactly), and the percentiles are those of that distribution.
    const double runs = static_cast<double>(a.runs);
    json& w = entry["weighted"];
    w["weight_total"] = a.weight_sum.Value() / runs;
    w["collision_rate"] = a.collision_weight.Value() / runs;
    w["near_miss_rate"] = a.near_miss_weight.Value() / runs;
    w["unnecessary_intervention_rate"] = a.unnecessary_weight.Value() / runs;
    w["min_rd_m"] = {{"mean", a.min_rd_weighted_sum_m.Value() / runs},
                     {"p01", NumberOrNull(a.min_rd_m.Quantile(0.01, runs))},
                     {"p05", NumberOrNull(a.min_rd_m.Quantile(0.05, runs))},
                     {"p50", NumberOrNull(a.min_rd_m.Quantile(0.50, runs))}};
    w["velocity_overshoot_mps"] = {
        {"p_avoid", a.avoid_weight.Value() / runs},
        {"mean_given_avoid",
         a.avoid_weight.Value() > 0.0 ? json(a.overshoot_weighted_sum_mps.Value() / a.avoid_weight.Value()) : json(nullptr)},
        {"p95_given_avoid", NumberOrNull(a.overshoot_mps.Quantile(0.95))}};
  }
  return entry;
}

AvoiderAggregate AvoiderAggregateFromJson(const nlohmann::json& e, const std::string& name) {
  const std::string at = "/avoiders/" + name;
  const auto fail = [&](const std::string& where, const std::string& why) -> std::runtime_error {
    return std::runtime_error(at + where + ": " + why);
  };
  const auto get = [&](const nlohmann::json& parent, const std::string& where, const char* key) -> const nlohmann::json& {
    if (!parent.is_object() || !parent.contains(key))
      throw fail(where + "/" + key, "missing (a report written by a saa without merge data?)");
    return parent.at(key);
  };
  const auto count = [&](const nlohmann::json& parent, const std::string& where, const char* key) {
    const nlohmann::json& v = get(parent, where, key);
    if (!v.is_number_unsigned()) throw fail(where + "/" + key, "must be an integer >= 0");
    return v.get<std::uint64_t>();
  };
  const auto number_or = [&](const nlohmann::json& parent, const std::string& where, const char* key, double null_value) {
    const nlohmann::json& v = get(parent, where, key);
    if (v.is_null()) return null_value;
    if (!v.is_number()) throw fail(where + "/" + key, "must be a number or null");
    return v.get<double>();
  };
  const auto sum = [&](const nlohmann::json& sums, const char* key) {
    const nlohmann::json& v = get(sums, "/sums", key);
    if (!v.is_array()) throw fail(std::string("/sums/") + key, "must be an array of numbers");
    std::vector<double> terms;
    for (const nlohmann::json& t : v) {
      if (!t.is_number() || !std::isfinite(t.get<double>()))
        throw fail(std::string("/sums/") + key, "must be an array of numbers");
      terms.push_back(t.get<double>());
    }
    return ExactSum::FromTerms(terms);
  };
  const auto histogram = [&](const nlohmann::json& parent, const std::string& where, const Histogram& like) {
    try {
      return Histogram::FromJson(get(parent, where, "histogram"), like);
    } catch (const std::runtime_error& ex) {
      throw fail(where + "/histogram", ex.what());
    }
  };
  if (e.contains("weighted")) throw fail("/weighted", "a weighted (importance-sampled) aggregate does not merge");
  AvoiderAggregate a;
  a.name = name;
  a.runs = count(e, "", "runs"), a.collisions = count(e, "", "collisions"), a.diverged = count(e, "", "diverged");
  a.errors = count(e, "", "errors");
  if (!e.contains("failed_runs"))
    throw fail("/failed_runs", "missing: a report of saa before 0.3.0, whose rates left failed runs out; run the campaign again");
  a.failed = count(e, "", "failed_runs");
  a.near_misses = count(e, "", "near_misses");
  {
    const nlohmann::json& m = get(e, "", "near_miss_m");
    if (!m.is_number() || !(m.get<double>() > 0.0)) throw fail("/near_miss_m", "must be a number > 0");
    a.near_miss_m = m.get<double>();
  }
  if (e.contains("induced_collisions"))
    a.induced = count(e, "", "induced_collisions"), a.resolved = count(e, "", "resolved_collisions");
  const nlohmann::json& rd = get(e, "", "min_rd_m");
  a.min_rd_m = histogram(rd, "/min_rd_m", a.min_rd_m);
  const nlohmann::json& over = get(e, "", "velocity_overshoot_mps");
  a.avoid_runs = count(over, "/velocity_overshoot_mps", "runs_with_avoid");
  a.overshoot_max_mps = number_or(over, "/velocity_overshoot_mps", "max", -std::numeric_limits<double>::infinity());
  a.overshoot_mps = histogram(over, "/velocity_overshoot_mps", a.overshoot_mps);
  const nlohmann::json& solve = get(e, "", "solve_time_us");
  a.solve_time_max_us = number_or(solve, "/solve_time_us", "max", 0.0);
  a.solve_time_us = histogram(solve, "/solve_time_us", a.solve_time_us);
  a.solver_failures = count(e, "", "solver_failures"), a.solver_stopped = count(e, "", "solver_stopped");
  const nlohmann::json& statuses = get(e, "", "solver_statuses");
  if (!statuses.is_object()) throw fail("/solver_statuses", "must be an object of counts");
  for (const auto& [status, n] : statuses.items()) {
    if (!n.is_number_unsigned()) throw fail("/solver_statuses/" + status, "must be an integer >= 0");
    a.solver_statuses[status] = n.get<std::uint64_t>();
  }
  const auto encounters = [&](const char* key) {
    const nlohmann::json& list = get(e, "", key);
    const std::string where = std::string("/") + key;
    if (!list.is_array()) throw fail(where, "must be an array");
    std::vector<std::uint64_t> out;
    for (const nlohmann::json& k : list) {
      if (!k.is_number_unsigned()) throw fail(where, "must hold encounter indices");
      out.push_back(k.get<std::uint64_t>());
    }
    if (!std::is_sorted(out.begin(), out.end())) throw fail(where, "must be in increasing order");
    return out;
  };
  a.collided_encounters = encounters("collided_encounters");
  a.failed_encounters = encounters("failed_encounters");
  const nlohmann::json& sums = get(e, "", "sums");
  a.min_rd_sum_m = sum(sums, "min_rd_m");
  a.overshoot_sum_mps = sum(sums, "velocity_overshoot_mps");
  a.time_in_avoid_sum_s = sum(sums, "time_in_avoid_s");
  a.time_in_coast_sum_s = sum(sums, "time_in_coast_s");
  a.path_deviation_sum_m = sum(sums, "path_deviation_m");
  a.interventions_sum = count(sums, "/sums", "interventions");
  a.unnecessary = count(get(e, "", "interventions"), "/interventions", "unnecessary");
  a.unnecessary_weight = ExactSum::FromTerms({static_cast<double>(a.unnecessary)});
  const nlohmann::json& deviation = get(e, "", "path_deviation_m");
  a.path_deviation_max_m = number_or(deviation, "/path_deviation_m", "max", 0.0);
  a.path_deviation_m = histogram(deviation, "/path_deviation_m", a.path_deviation_m);
  a.simulated_s = sum(sums, "simulated_s");
  // The unweighted sums of a campaign: every weight 1.
  a.weight_sum = ExactSum::FromTerms({static_cast<double>(a.runs)});
  a.collision_weight = ExactSum::FromTerms({static_cast<double>(a.counted())});
  a.near_miss_weight = ExactSum::FromTerms({static_cast<double>(a.near_misses)});
  a.min_rd_weighted_sum_m = a.min_rd_sum_m, a.avoid_weight = ExactSum::FromTerms({static_cast<double>(a.avoid_runs)});
  a.overshoot_weighted_sum_mps = a.overshoot_sum_mps;
  a.failures = FailuresFromJson(e, at);
  a.sensitivity = SensitivityFromJson(e.contains("sensitivity") ? e.at("sensitivity") : nlohmann::json(), at + "/sensitivity");
  const auto sum_of = [](const Tallies& t, std::uint64_t Tally::*field) {
    std::uint64_t n = 0;
    for (const auto& [key, tally] : t) n += tally.*field;
    return n;
  };
  if (sum_of(a.failures.causes, &Tally::collisions) != a.counted() ||
      sum_of(a.failures.causes, &Tally::near_misses) != a.near_misses) {
    throw fail("/causes", "must give every counted collision and near miss one cause");
  }
  for (const auto& [breakdown, t] : {std::pair{"object_class", &a.failures.by_class}, std::pair{"pilot", &a.failures.by_pilot},
                                     std::pair{"approach_sector", &a.failures.by_sector}}) {
    if (sum_of(*t, &Tally::runs) != a.runs || sum_of(*t, &Tally::collisions) != a.counted()) {
      throw fail(std::string("/breakdowns/") + breakdown, "must sum to the runs and the counted collisions");
    }
  }
  if (a.collided_encounters.size() != a.collisions) throw fail("/collided_encounters", "must list one encounter per collision");
  if (a.failed_encounters.size() != a.failed) throw fail("/failed_encounters", "must list one encounter per failed run");
  // Every errored run is failed (it has no flight to collide in); a failed run errored or diverged.
  if (static_cast<std::uint64_t>(a.min_rd_m.total()) > a.runs || a.errors > a.runs || a.collisions > a.runs - a.errors ||
      a.failed < a.errors || a.failed > a.errors + a.diverged || a.counted() + a.near_misses > a.runs ||
      a.unnecessary > a.avoid_runs || static_cast<std::uint64_t>(a.path_deviation_m.total()) > a.runs) {
    throw fail("",
               "its counts disagree (runs, errors, diverged, collisions, failed_runs, near_misses, interventions, histograms)");
  }
  return a;
}

json AvoidersReportJson(const std::vector<AvoiderAggregate>& aggregates) {
  const AvoiderAggregate* none = nullptr;
  for (const AvoiderAggregate& a : aggregates) {
    if (a.name == "none") none = &a;
  }
  json avoiders = json::object();
  for (const AvoiderAggregate& a : aggregates) {
    json entry = AvoiderAggregateJson(a);
    if (none && &a != none) {
      const RiskRatio rr = RiskRatioKatz(a.counted(), a.runs, none->counted(), none->runs);
      entry["risk_ratio_vs_none"] = {{"value", rr.value}, {"ci95", {rr.ci.lo, rr.ci.hi}}};
      entry["induced_collisions"] = a.induced;
      entry["resolved_collisions"] = a.resolved;
      entry["mcnemar_p_vs_none"] = McNemarExactP(a.induced, a.resolved);
    }
    avoiders[a.name] = entry;
  }
  return avoiders;
}

}  // namespace saa::reports
