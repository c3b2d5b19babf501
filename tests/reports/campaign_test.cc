#include "reports/campaign.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "reports/statistics.h"
#include "testing/files.h"
#include "testing/reports.h"

namespace saa::reports {
namespace {

using runner::EncounterRecord;
using runner::RecordFromJson;
using runner::RunEncounter;

sampler::CampaignConfig Small(std::uint64_t encounters = 24) {
  sampler::CampaignConfig c;
  c.encounters = encounters;
  c.avoiders = {"none", "guidance"};
  c.block_size = 8;
  c.distribution.duration_s = 16.0;
  return c;
}

using saa::testing::Comparable;
nlohmann::json Comparable(const sampler::CampaignConfig& c, const CampaignResult& r) {
  return Comparable(nlohmann::json::parse(CampaignReportJson(c, r).dump()));
}
using saa::testing::Slurp;

std::vector<EncounterRecord> Records(const std::string& path, const sampler::CampaignConfig& c) {
  std::vector<EncounterRecord> out;
  std::istringstream lines(Slurp(path));
  for (std::string line; std::getline(lines, line);) out.push_back(RecordFromJson(nlohmann::json::parse(line), c.avoiders));
  return out;
}

TEST(Campaign, OneAndTwoThreadsGiveIdenticalRecordsAndAggregates) {
  const sampler::CampaignConfig c = Small();
  RunOptions one, two;
  one.threads = 1, two.threads = 2;
  one.records = ::testing::TempDir() + "/records1.jsonl";
  two.records = ::testing::TempDir() + "/records2.jsonl";
  const CampaignResult r1 = RunCampaign(c, one), r2 = RunCampaign(c, two);
  EXPECT_EQ(Comparable(c, r1), Comparable(c, r2));
  const std::vector<EncounterRecord> a = Records(one.records, c), b = Records(two.records, c);
  ASSERT_EQ(a.size(), 48u);
  EXPECT_EQ(a, b);
  // Every avoider flew the same encounters: both lists name 0 … 23 in order.
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].encounter, i / 2);
}

TEST(Campaign, EveryBaselineIsDeterministicAcrossThreadsAndCountsItsSolverStatuses) {
  // Stateful solvers (Ipopt's re-optimisation, warm starts) must not leak between encounters:
  // a worker's history differs with the thread count, the records must not.
  sampler::CampaignConfig c = Small(4);
  c.block_size = 1;  // four blocks, so that both threads fly mpc
  c.distribution.duration_s = 10.0;
  c.avoiders = {"none", "mpc", "vo", "velocity_limit", "field"};
  RunOptions one, two;
  one.threads = 1, two.threads = 2;
  one.records = ::testing::TempDir() + "/baselines1.jsonl";
  two.records = ::testing::TempDir() + "/baselines2.jsonl";
  const CampaignResult r1 = RunCampaign(c, one), r2 = RunCampaign(c, two);
  EXPECT_EQ(Comparable(c, r1), Comparable(c, r2));
  const std::vector<EncounterRecord> a = Records(one.records, c), b = Records(two.records, c);
  EXPECT_EQ(a, b);  // including each record's solver statuses
  std::int64_t mpc_solves = 0;
  for (const EncounterRecord& r : a) {
    if (c.avoiders[static_cast<std::size_t>(r.avoider)] == "mpc") mpc_solves += r.solves;
  }
  ASSERT_GT(mpc_solves, 0) << "no encounter made mpc solve";
  const AvoiderAggregate& mpc = r1.avoiders[1];
  std::uint64_t counted = 0;
  for (const auto& [status, n] : mpc.solver_statuses) {
    if (!status.starts_with("held_")) counted += n;  // held plans and fallbacks are not solves
  }
  EXPECT_EQ(counted, static_cast<std::uint64_t>(mpc_solves));  // every solve has a status
  EXPECT_GT(mpc.solver_statuses.count("Solve_Succeeded"), 0u);
  const nlohmann::json report = nlohmann::json::parse(CampaignReportJson(c, r1).dump());
  EXPECT_EQ(report["avoiders"]["mpc"]["solver_statuses"]["Solve_Succeeded"].get<std::uint64_t>(),
            mpc.solver_statuses.at("Solve_Succeeded"));
}

TEST(Campaign, ResumedCampaignEqualsAnUninterruptedOne) {
  const sampler::CampaignConfig c = Small();
  const CampaignResult whole = RunCampaign(c, {});
  RunOptions first;
  first.journal = ::testing::TempDir() + "/journal.jsonl";
  std::remove(first.journal.c_str());
  first.stop_after = 8;  // "killed" after the first block
  const CampaignResult partial = RunCampaign(c, first);
  EXPECT_EQ(partial.encounters_done, 8u);
  // The interruption also cut a line in half.
  { std::ofstream(first.journal, std::ios::app) << "{\"block\": 1, \"records\": [{\"enc"; }
  RunOptions again = first;
  again.stop_after = 0;
  again.resume = true;
  again.threads = 2;
  const CampaignResult resumed = RunCampaign(c, again);
  EXPECT_EQ(resumed.resumed_encounters, 8u);
  EXPECT_EQ(resumed.encounters_done, 24u);
  EXPECT_EQ(Comparable(c, resumed), Comparable(c, whole));
  // The journal now holds the header and three whole blocks.
  std::istringstream lines(Slurp(first.journal));
  int n = 0;
  for (std::string line; std::getline(lines, line);) {
    EXPECT_FALSE(nlohmann::json::parse(line, nullptr, false).is_discarded()) << line;
    ++n;
  }
  EXPECT_EQ(n, 4);
  // Resuming another campaign from this journal is refused.
  sampler::CampaignConfig other = c;
  other.seed = 99;
  EXPECT_THROW(RunCampaign(other, again), engine::InputError);
}

TEST(Campaign, InjectedDivergenceIsCountedAndTheCampaignFinishes) {
  sampler::CampaignConfig c = Small(16);
  c.inject_divergence = {3, 11};
  RunOptions o;
  o.records = ::testing::TempDir() + "/records_diverged.jsonl";
  const CampaignResult r = RunCampaign(c, o);
  const nlohmann::ordered_json report = CampaignReportJson(c, r);
  const std::vector<EncounterRecord> records = Records(o.records, c);
  for (std::size_t a = 0; a < c.avoiders.size(); ++a) {
    const std::string& name = c.avoiders[a];
    const auto& entry = report["avoiders"][name];
    EXPECT_EQ(entry["runs"], 16);
    EXPECT_EQ(entry["diverged"], 2);
    EXPECT_EQ(entry["errors"], 0);
    // Brute force from the records: a diverged run counts against the avoider as a collision
    // (in the rate, over all 16 runs), and is listed as failed unless it had collided first.
    std::uint64_t counted = 0;
    std::vector<std::uint64_t> failed;
    for (const EncounterRecord& rec : records) {
      if (rec.avoider != static_cast<int>(a)) continue;
      counted += rec.collision || rec.outcome != runner::Outcome::kOk;
      if (rec.outcome != runner::Outcome::kOk && !rec.collision) failed.push_back(rec.encounter);
    }
    EXPECT_EQ(entry["failed_encounters"].get<std::vector<std::uint64_t>>(), failed) << name;
    EXPECT_EQ(entry["failed_runs"], failed.size()) << name;
    EXPECT_DOUBLE_EQ(entry["collision_rate"].get<double>(), static_cast<double>(counted) / 16.0) << name;
    EXPECT_DOUBLE_EQ(entry["collision_rate_upper95"].get<double>(), ClopperPearsonUpper(counted, 16, 0.95)) << name;
    EXPECT_EQ(entry["collisions"].get<std::uint64_t>() + failed.size(), counted) << name;
  }
  EXPECT_FALSE(report["avoiders"]["guidance"]["failed_encounters"].empty()) << "nothing here tests a failed run";
  EXPECT_EQ(report["complete"], true);
}

TEST(Campaign, NearMissesAreTheRunsThatStayedClearByLessThanTheMargin) {
  sampler::CampaignConfig c = Small(24);
  c.near_miss_m = 3.0;  // wide, so that the small campaign has some
  c.inject_divergence = {5};
  RunOptions o;
  o.records = ::testing::TempDir() + "/records_near_miss.jsonl";
  const CampaignResult r = RunCampaign(c, o);
  const nlohmann::ordered_json report = CampaignReportJson(c, r);
  const std::vector<EncounterRecord> records = Records(o.records, c);
  std::uint64_t total = 0;
  for (std::size_t a = 0; a < c.avoiders.size(); ++a) {
    const auto& entry = report["avoiders"][c.avoiders[a]];
    // By brute force: clear (min R_d >= 0), by less than the margin, and neither collided nor failed.
    std::uint64_t near = 0;
    for (const EncounterRecord& rec : records) {
      if (rec.avoider != static_cast<int>(a)) continue;
      near += !rec.collision && rec.outcome == runner::Outcome::kOk && rec.min_rd_m >= 0.0 && rec.min_rd_m < 3.0;
    }
    EXPECT_EQ(entry["near_misses"], near) << c.avoiders[a];
    EXPECT_EQ(entry["near_miss_m"], 3.0);
    EXPECT_DOUBLE_EQ(entry["near_miss_rate"].get<double>(), static_cast<double>(near) / 24.0);
    const Interval w = WilsonInterval(near, 24);
    EXPECT_DOUBLE_EQ(entry["near_miss_rate_ci95"][0].get<double>(), w.lo);
    EXPECT_DOUBLE_EQ(entry["near_miss_rate_ci95"][1].get<double>(), w.hi);
    total += near;
  }
  EXPECT_GT(total, 0u) << "no near miss at all: the test tests nothing";
  // The margin is part of the campaign: aggregates of another margin do not merge.
  AvoiderAggregate other = r.avoiders[0];
  other.near_miss_m = 0.5;
  AvoiderAggregate mine = r.avoiders[0];
  EXPECT_THROW(mine.Merge(other), std::invalid_argument);
  // And the reader holds it to its rule.
  nlohmann::json bad = {{"campaign", {{"near_miss_m", 0}}}};
  EXPECT_THROW(sampler::CampaignFromJson(bad, "near.json"), engine::ConfigError);
}

TEST(Campaign, SampledEncounterReplaysToTheSameRecord) {
  // What `saa sample --encounter K` prints, parsed back, flies exactly the campaign's encounter.
  const sampler::CampaignConfig c = Small(8);
  RunOptions o;
  o.records = ::testing::TempDir() + "/records_replay.jsonl";
  RunCampaign(c, o);
  const std::vector<EncounterRecord> records = Records(o.records, c);
  for (const EncounterRecord& rec : records) {
    engine::Config e = engine::ConfigFromJson(
        nlohmann::json::parse(engine::ConfigToJson(sampler::SampleEncounter(c, rec.encounter)).dump()), "sample");
    e.avoider.name = c.avoiders[static_cast<std::size_t>(rec.avoider)];
    EXPECT_EQ(RunEncounter(e, rec.encounter, rec.avoider), rec) << "encounter " << rec.encounter;
  }
}

TEST(Campaign, HistogramQuantilesAndExactMerge) {
  Histogram h(0.0, 0.1, 100);
  for (int i = 0; i < 1000; ++i) h.Add(i / 100.0);  // uniform on [0, 10)
  EXPECT_NEAR(h.Quantile(0.5), 5.0, 0.1);
  EXPECT_NEAR(h.Quantile(0.05), 0.5, 0.1);
  h.Add(-1.0);
  h.Add(20.0);
  EXPECT_EQ(h.underflow, 1);
  EXPECT_EQ(h.overflow, 1);
  EXPECT_EQ(h.total(), 1002);
  Histogram log(-2.0, 0.02, 400, true);
  log.Add(3.0);
  EXPECT_NEAR(log.Quantile(0.5), 3.0, 3.0 * 0.05);
}

TEST(Campaign, WeightedHistogramsAndAggregatesGiveTheWeightedDistribution) {
  // Uniform on [0, 10), the upper half weighing 2: the weighted median is where a third of the
  // mass lies below 5 and the rest above, 5 + (750 − 500)/1000 × 5 = 6.25; counts stay counts.
  Histogram h(0.0, 0.1, 100);
  for (int i = 0; i < 1000; ++i) h.Add(i / 100.0, i < 500 ? 1.0 : 2.0);
  EXPECT_TRUE(h.weighted);
  EXPECT_EQ(h.total(), 1000);
  EXPECT_DOUBLE_EQ(h.total_mass(), 1500.0);
  EXPECT_NEAR(h.Quantile(0.5), 6.25, 0.1);
  // Normalised by the run count instead (importance weights averaging below 1), a quantile the
  // mass never reaches is NaN rather than the top of the range.
  EXPECT_TRUE(std::isnan(h.Quantile(0.9, 2000.0)));
  EXPECT_NEAR(h.Quantile(0.25, 2000.0), 5.0, 0.1);  // a mass of 500 of 2000 lies below 5

  AvoiderAggregate plain, weighted;
  EncounterRecord hit, miss;
  hit.collision = true, hit.min_rd_m = -0.5;
  miss.min_rd_m = 3.0;
  for (int i = 0; i < 10; ++i) {
    plain.Add(i < 2 ? hit : miss, 1.5);
    weighted.Add(i < 2 ? hit : miss, 1.5, i < 2 ? 0.1 : 1.0);
  }
  EXPECT_FALSE(plain.weighted);
  EXPECT_FALSE(AvoiderAggregateJson(plain).contains("weighted"));
  const nlohmann::ordered_json w = AvoiderAggregateJson(weighted);
  EXPECT_EQ(w["collisions"], 2);  // counts are counts
  EXPECT_DOUBLE_EQ(w["weighted"]["collision_rate"].get<double>(), 0.2 / 10.0);
  EXPECT_DOUBLE_EQ(w["weighted"]["weight_total"].get<double>(), 8.2 / 10.0);
  EXPECT_DOUBLE_EQ(w["weighted"]["min_rd_m"]["mean"].get<double>(), (0.2 * -0.5 + 8.0 * 3.0) / 10.0);
}

}  // namespace
}  // namespace saa::reports
