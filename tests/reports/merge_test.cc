#include "reports/merge.h"

#include <fstream>
#include <random>
#include <set>

#include <gtest/gtest.h>

#include "engine/json_input.h"
#include "reports/campaign.h"
#include "runner/output_file.h"
#include "testing/files.h"
#include "testing/reports.h"

namespace saa::reports {
namespace {

using runner::EncounterRecord;
using runner::OutputFile;
using runner::Ranges;
using saa::testing::Comparable;
using saa::testing::FreshDir;
using saa::testing::Slurp;

sampler::CampaignConfig Small(std::uint64_t encounters = 24) {
  sampler::CampaignConfig c;
  c.encounters = encounters;
  c.avoiders = {"none", "guidance"};
  c.block_size = 4;
  c.distribution.duration_s = 8.0;
  c.base.perception.mode = engine::PerceptionMode::kGroundTruth;
  c.inject_divergence = {6};  // a diverged run is merged like any other
  return c;
}

std::string Write(const std::string& path, const nlohmann::ordered_json& j) {
  OutputFile f(path);
  f.Write(j.dump(2) + "\n");
  f.Commit();
  return path;
}

std::string RunPart(const std::string& dir, const std::string& name, const sampler::CampaignConfig& c, const RunOptions& o) {
  return Write(dir + "/" + name, CampaignReportJson(c, RunCampaign(c, o)));
}

nlohmann::json Parsed(const nlohmann::ordered_json& j) { return Comparable(nlohmann::json::parse(j.dump())); }

// Random records, aggregated in encounter order, and in random disjoint parts merged in a
// random order: the same report entries, to the last bit.
TEST(Merge, AggregatesOfDisjointPartsMergeIntoTheAggregateOfTheirUnion) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<EncounterRecord> records;
  for (std::uint64_t k = 0; k < 3000; ++k) {
    EncounterRecord r;
    r.encounter = k;
    r.outcome = u(rng) < 0.01 ? runner::Outcome::kError : u(rng) < 0.01 ? runner::Outcome::kDiverged : runner::Outcome::kOk;
    r.collision = u(rng) < 0.1 && r.outcome != runner::Outcome::kError;  // an errored run has no flight
    r.min_rd_m = -5.0 + 60.0 * u(rng) * u(rng);  // reaches both overflow and underflow bins
    r.max_speed_in_avoid_mps = u(rng) < 0.5 ? 3.0 * u(rng) : std::numeric_limits<double>::quiet_NaN();
    r.time_in_avoid_s = 10.0 * u(rng);
    r.interventions = static_cast<std::int64_t>(rng() % 5);
    r.solves = static_cast<std::int64_t>(rng() % 3);
    r.solve_time_mean_us = 1e3 * u(rng);
    r.solve_time_max_us = 2e3 * u(rng);
    if (r.solves) r.solver_statuses = {{u(rng) < 0.5 ? "Solve_Succeeded" : "Maximum_Iterations_Exceeded", r.solves}};
    r.simulated_s = 30.0 * u(rng);
    // What the failure parts sum: causes with and without details, labels, bearings, warnings.
    static const char* const kCauses[] = {"avoider", "track_lost", "solver", ""};
    static const char* const kClasses[] = {"car", "static", "moving", ""};
    const bool near = !r.collision && r.outcome == runner::Outcome::kOk && r.min_rd_m >= 0.0 && r.min_rd_m < 0.5;
    if (r.collision || r.outcome != runner::Outcome::kOk || near) {
      r.cause = kCauses[rng() % 4];
      if (r.cause == "track_lost") r.cause_detail = u(rng) < 0.5 ? "in_view" : "blind_sector";
    }
    r.object = static_cast<int>(rng() % 3);
    r.object_class = kClasses[rng() % 4], r.pilot = u(rng) < 0.5 ? "careless" : "constant";
    r.approach_bearing_deg = u(rng) < 0.1 ? std::numeric_limits<double>::quiet_NaN() : -180.0 + 360.0 * u(rng);
    r.warning_time_s = u(rng) < 0.2 ? std::numeric_limits<double>::quiet_NaN() : -2.0 + 20.0 * u(rng);
    r.omega_depth_m = r.collision ? 2.0 * u(rng) : 0.0;
    records.push_back(r);
  }
  AvoiderAggregate whole;
  whole.name = "x";
  for (const EncounterRecord& r : records) whole.Add(r, 1.5);
  std::vector<AvoiderAggregate> parts(5);
  for (AvoiderAggregate& p : parts) p.name = "x";
  for (const EncounterRecord& r : records) parts[rng() % parts.size()].Add(r, 1.5);
  std::shuffle(parts.begin(), parts.end(), rng);
  AvoiderAggregate merged = parts[0];
  for (std::size_t i = 1; i < parts.size(); ++i) merged.Merge(parts[i]);
  EXPECT_EQ(AvoiderAggregateJson(merged), AvoiderAggregateJson(whole));
  // Every counted collision and near miss has one cause (records without one: unattributed),
  // and every run is in one group of each breakdown.
  const nlohmann::ordered_json j = AvoiderAggregateJson(whole);
  std::uint64_t caused = 0, near = 0, detailed = 0;
  for (const auto& [cause, c] : j["causes"].items()) {
    caused += c["collisions"].get<std::uint64_t>(), near += c["near_misses"].get<std::uint64_t>();
    if (c.contains("details")) {
      for (const auto& [detail, d] : c["details"].items()) detailed += d["collisions"].get<std::uint64_t>();
    }
  }
  EXPECT_EQ(caused, whole.counted());
  EXPECT_EQ(near, whole.near_misses);
  EXPECT_GT(j["causes"]["unattributed"]["collisions"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(detailed, j["causes"]["track_lost"]["collisions"].get<std::uint64_t>());
  for (const char* breakdown : {"object_class", "pilot", "approach_sector"}) {
    std::uint64_t runs = 0, collisions = 0;
    for (const auto& [group, g] : j["breakdowns"][breakdown].items()) {
      runs += g["runs"].get<std::uint64_t>(), collisions += g["collisions"].get<std::uint64_t>();
    }
    EXPECT_EQ(runs, whole.runs) << breakdown;
    EXPECT_EQ(collisions, whole.counted()) << breakdown;
  }
  EXPECT_EQ(j["breakdowns"]["approach_sector"].size(), 10u) << "eight sectors, never in range, no object";
  // Each part also reads back from its report entry exactly.
  const nlohmann::json entry = nlohmann::json::parse(AvoiderAggregateJson(parts[1]).dump());
  EXPECT_EQ(AvoiderAggregateJson(AvoiderAggregateFromJson(entry, "x")), AvoiderAggregateJson(parts[1]));
  // The naive sums would not have agreed: the reordering matters for doubles.
  double forward = 0.0, by_parts = 0.0;
  for (const EncounterRecord& r : records) forward += r.time_in_avoid_s;
  for (const AvoiderAggregate& p : parts) by_parts += p.time_in_avoid_sum_s.Value();
  EXPECT_NE(forward, by_parts);
}

// A part that resumed another build's journal names both builds; the merged report names every
// build of every part, and none when they all are one.
TEST(Merge, TheMergedReportNamesEveryBuildOfItsParts) {
  const std::string dir = FreshDir("merge_builds");
  const sampler::CampaignConfig c = Small(8);
  std::vector<std::string> parts;
  std::vector<nlohmann::ordered_json> reports;
  for (std::uint64_t i : {0, 1}) {
    RunOptions o;
    o.shard = {i, 2, false};
    reports.push_back(CampaignReportJson(c, RunCampaign(c, o)));
    parts.push_back(Write(dir + "/part" + std::to_string(i) + ".json", reports.back()));
  }
  EXPECT_FALSE(MergeReports(parts, false).report.contains("builds")) << "one build: nothing to name";
  const nlohmann::ordered_json other = {{"tool_version", "0.1.0"}, {"tool_commit", "0123456789ab"}};
  const nlohmann::ordered_json mine = {{"tool_version", reports[1]["tool_version"]}, {"tool_commit", reports[1]["tool_commit"]}};
  reports[1]["builds"] = {other, mine};
  Write(parts[1], reports[1]);
  const nlohmann::ordered_json merged = MergeReports(parts, false).report;
  ASSERT_TRUE(merged.contains("builds"));
  EXPECT_EQ(merged["builds"], nlohmann::ordered_json({mine, other})) << "each build once, in the parts' order";
}

TEST(Merge, ShardsAndRangesMergeIntoTheSingleRunsReport) {
  const std::string dir = FreshDir("merge_equal");
  const sampler::CampaignConfig c = Small();
  RunOptions one;
  one.threads = 2;
  const nlohmann::ordered_json single = CampaignReportJson(c, RunCampaign(c, one));
  for (const bool contiguous : {false, true}) {
    std::vector<std::string> parts;
    for (std::uint64_t i : {2, 0, 1}) {  // any order
      RunOptions o;
      o.threads = 1;
      o.shard = {i, 3, contiguous};
      parts.push_back(RunPart(dir, "shard" + std::to_string(i) + (contiguous ? "c" : "i") + ".json", c, o));
      const nlohmann::json part = nlohmann::json::parse(Slurp(parts.back()));
      EXPECT_FALSE(part["complete"]);
      EXPECT_EQ(part["shard"]["index"], i);
      EXPECT_TRUE(part["shard"]["complete"]);
      if (!contiguous) {
        EXPECT_TRUE(part["encounters_covered"].is_null()) << "interleaved shards hold several ranges";
      }
    }
    const MergeResult m = MergeReports(parts, false);
    EXPECT_TRUE(m.missing.empty());
    EXPECT_EQ(Parsed(m.report), Parsed(single)) << (contiguous ? "contiguous" : "interleaved");
    // The merged file is the single run's, key for key in its order (timing aside).
    nlohmann::ordered_json a = m.report, b = single;
    for (auto* r : {&a, &b}) {
      r->erase("wall_time_s"), r->erase("threads");
      for (auto& [name, e] : (*r)["avoiders"].items()) e.erase("solve_time_us");
    }
    EXPECT_EQ(a.dump(), b.dump());
  }
  // Ranges run alone with first/encounters, and a merged report merged again.
  RunOptions o;
  o.threads = 1;
  // A campaign stopped after [0, 8), and the contiguous second half [12, 24): [8, 12) missing.
  o.stop_after = 8;
  const std::string head = RunPart(dir, "head.json", c, o);
  RunOptions tail_opts;
  tail_opts.threads = 1;
  tail_opts.shard = {1, 2, true};
  const std::string tail = RunPart(dir, "tail.json", c, tail_opts);
  const MergeResult partial = MergeReports({head, tail}, true);
  EXPECT_FALSE(partial.report["complete"]);
  EXPECT_EQ(partial.missing, (Ranges{{8, 12}}));
  EXPECT_EQ(partial.report["covered_ranges"], nlohmann::ordered_json::parse("[[0, 8], [12, 24]]"));
  RunOptions middle_opts;
  middle_opts.threads = 1;
  middle_opts.shard = {0, 2, true};
  const std::string middle_all = RunPart(dir, "first_half.json", c, middle_opts);
  const std::string merged_half = Write(dir + "/merged_half.json", MergeReports({tail}, true).report);
  EXPECT_EQ(Parsed(MergeReports({middle_all, merged_half}, false).report), Parsed(single));
}

TEST(Merge, RefusesPartsOfOtherCampaignsOverlapsGapsAndDamagedParts) {
  const std::string dir = FreshDir("merge_refusals");
  const sampler::CampaignConfig c = Small(16);
  const auto part = [&](const std::string& name, const sampler::CampaignConfig& cc, runner::Shard s) {
    RunOptions o;
    o.threads = 1, o.shard = s;
    return RunPart(dir, name, cc, o);
  };
  const std::string p0 = part("p0.json", c, {0, 2, false}), p1 = part("p1.json", c, {1, 2, false});
  ASSERT_NO_THROW(MergeReports({p0, p1}, false));
  const auto refused = [&](const std::vector<std::string>& parts, const std::string& why, bool allow_partial = false) {
    try {
      MergeReports(parts, allow_partial);
      ADD_FAILURE() << "merged, expected: " << why;
    } catch (const engine::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
    }
  };
  sampler::CampaignConfig seed = c, avoiders = c;
  seed.seed = 2;
  avoiders.avoiders = {"guidance", "none"};
  refused({p0, part("seed.json", seed, {1, 2, false})}, "their campaign_hashs differ");
  refused({p0, part("avoiders.json", avoiders, {1, 2, false})}, "differ");
  refused({p0, p0}, "overlap: both hold encounters [0, 4)");
  refused({p0, part("contiguous.json", c, {1, 2, true})}, "overlap");
  refused({p0}, "8 of the campaign's 16 encounters are in no part: [4, 8), [12, 16)");
  // Identity fields edited one at a time.
  const nlohmann::ordered_json good = nlohmann::ordered_json::parse(Slurp(p1));
  const auto edited = [&](const std::string& name, const std::function<void(nlohmann::ordered_json&)>& edit) {
    nlohmann::ordered_json j = good;
    edit(j);
    return Write(dir + "/" + name, j);
  };
  refused({p0, edited("tool.json", [](auto& j) { j["tool_version"] = "0.0.1"; })}, "their tool_versions differ");
  refused({p0, edited("requested.json", [](auto& j) { j["encounters_requested"] = 32; })}, "differ");
  refused({p0, edited("plugins.json", [](auto& j) {
             j["plugins"] = nlohmann::ordered_json::parse(R"([{"name":"p","path":"/x.so","sha256":"00","avoiders":["q"]}])");
           })},
          "their plugins differ");
  refused({p0, edited("count.json", [](auto& j) { j["avoiders"]["guidance"]["collisions"] = 99; })},
          "count.json: /avoiders/guidance/collisions");
  refused({p0, edited("hist.json", [](auto& j) { j["avoiders"]["guidance"]["min_rd_m"]["histogram"]["counts"][500] = 7; })},
          "hist.json: /avoiders/guidance");
  refused({p0, edited("mean.json", [](auto& j) { j["avoiders"]["guidance"]["min_rd_m"]["mean"] = 1.0; })},
          "/avoiders/guidance/min_rd_m/mean: disagrees with the part's own");
  refused({p0, edited("old.json", [](auto& j) { j.erase("covered_ranges"); })}, "without merge data");
  refused({p0, edited("sums.json", [](auto& j) { j["avoiders"]["none"].erase("sums"); })}, "/avoiders/none/sums: missing");
  refused({p0, edited("range.json", [](auto& j) { j["covered_ranges"] = nlohmann::ordered_json::parse("[[4, 8], [12, 20]]"); })},
          "outside the campaign's [0, 16)");
  refused({p0, edited("weighted.json", [](auto& j) { j["avoiders"]["none"]["weighted"] = nlohmann::ordered_json::object(); })},
          "weighted");
  refused({p0, dir + "/missing.json"}, "cannot open");
  refused({p0, dir}, "not a regular file");
  std::ofstream(dir + "/truncated.json") << Slurp(p1).substr(0, 100);
  refused({p0, dir + "/truncated.json"}, "truncated.json");
}

}  // namespace
}  // namespace saa::reports
