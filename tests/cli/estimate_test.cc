// saa estimate end to end, on the shipped nominal model.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "testing/files.h"
#include "testing/saa_cli.h"

namespace {

using saa::testing::Saa;
using saa::testing::Slurp;
using nlohmann::json;

const std::string kNominal = std::string(SAA_SOURCE_DIR) + "/configs/campaign_nominal.json";

json Estimate(const std::string& name, const std::string& args) {
  const std::string out = ::testing::TempDir() + "/" + name + ".json";
  const auto r = Saa("estimate " + kNominal + " --out " + out + " " + args);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return r.exit_code == 0 ? json::parse(Slurp(out)) : json();
}

TEST(SaaEstimateStatistical, TheThreeMethodsAgreeOnThePilotAloneUnderTheNominalModel) {
  // p is a few per cent here, so naive Monte Carlo is cheap and the reference.
  const json mc = Estimate("none_mc", "--avoider none --method mc --relative-error 0.12 --max-runs 6000 --seed 3");
  const json ce = Estimate("none_ce", "--avoider none --method ce --relative-error 0.12 --ce-samples 500 --max-runs 8000 --seed 4");
  const json ams =
      Estimate("none_ams", "--avoider none --method ams --relative-error 0.15 --particles 150 --kill 15 --moves 3 --max-runs 12000 --seed 5");
  ASSERT_FALSE(mc.is_null() || ce.is_null() || ams.is_null());
  const double p = mc["p"].get<double>();
  EXPECT_GT(p, 0.01);
  EXPECT_LT(p, 0.06);  // the calibration docs/estimate.md states: the pilot alone collides in 1–5 %
  for (const json* e : {&mc, &ce, &ams}) {
    SCOPED_TRACE((*e)["method"].get<std::string>());
    EXPECT_EQ((*e)["schema"], "saa.estimate");
    EXPECT_TRUE((*e)["target_reached"].get<bool>());
    // Each pair of 95 % intervals overlaps.
    for (const json* f : {&mc, &ce, &ams}) {
      EXPECT_LE((*e)["ci95"][0].get<double>(), (*f)["ci95"][1].get<double>()) << (*f)["method"];
    }
    // Every run is counted, and ce and ams spent their runs on the failure region.
    std::uint64_t staged = 0;
    for (const json& s : (*e)["stages"]) staged += s["runs"].get<std::uint64_t>();
    EXPECT_EQ(staged, (*e)["runs"].get<std::uint64_t>());
    EXPECT_LT((*e)["worst"][0]["score"].get<double>(), 0.0);
  }
  // The aggregates are the nominal model's: ce's, weighted by p/q, has collision rate p; mc's,
  // unweighted, is a campaign's.
  EXPECT_NEAR(ce["aggregate"]["weighted"]["collision_rate"].get<double>(), ce["p"].get<double>(), 1e-12);
  EXPECT_NEAR(ce["aggregate"]["weighted"]["weight_total"].get<double>(), 1.0, 0.3);
  EXPECT_FALSE(mc["aggregate"].contains("weighted"));
  EXPECT_EQ(mc["aggregate"]["collision_rate"].get<double>(), p);
  EXPECT_TRUE(ams["aggregate"].is_null());
}

TEST(SaaEstimate, AKeptEncounterReplaysToItsScoreExactly) {
  const json e = Estimate("replay_ce", "--avoider guidance --method ce --ce-samples 100 --max-runs 300 --keep 3 --seed 7");
  ASSERT_EQ(e["worst"].size(), 3u);
  for (const json& w : e["worst"]) {
    const std::string file = saa::testing::WriteTemp("worst.json", w["config"].dump());
    const std::string summary = ::testing::TempDir() + "/worst_summary.json";
    const auto r = Saa("replay " + file + " --json " + summary);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json s = json::parse(Slurp(summary));
    EXPECT_EQ(s["avoider"], "guidance");
    EXPECT_EQ(s["min_rd_m"].get<double>(), w["score"].get<double>()) << "run " << w["run"];
    // And x, given to a campaign file, builds the same encounter.
    json campaign = json::parse(Slurp(kNominal));
    campaign["campaign"]["x"] = w["x"];
    campaign["campaign"]["seed"] = 7;
    const std::string given = saa::testing::WriteTemp("given.json", campaign.dump());
    const auto sampled = Saa("sample " + given + " --encounter " + std::to_string(w["run"].get<std::uint64_t>()));
    ASSERT_EQ(sampled.exit_code, 0) << sampled.output;
    json a = json::parse(sampled.output), b = w["config"];
    for (json* j : {&a, &b}) j->erase("description"), j->erase("encounter_model"), (*j)["avoider"].erase("name");
    EXPECT_EQ(a, b);
  }
}

TEST(SaaEstimate, TheSameSeedGivesTheSameReportForOneOrTwoThreads) {
  for (const char* method : {"ce --ce-samples 60", "ams --particles 30 --kill 3 --moves 2"}) {
    const std::string common = std::string("--avoider guidance --method ") + method + " --max-runs 240 --seed 11";
    json one = Estimate("threads1", common + " --threads 1"), two = Estimate("threads2", common + " --threads 2");
    ASSERT_FALSE(one.is_null() || two.is_null());
    for (json* j : {&one, &two}) {
      j->erase("threads"), j->erase("wall_time_s");
      if ((*j)["aggregate"].is_object()) (*j)["aggregate"].erase("solve_time_us");  // wall-clock measurements
    }
    EXPECT_EQ(one, two) << method;
  }
}

TEST(SaaEstimate, GateReadsTheUpperBoundOfAnEstimate) {
  const json e = Estimate("gate_mc", "--avoider none --method mc --max-runs 500 --seed 2");
  const std::string file = ::testing::TempDir() + "/gate_mc.json";
  const double upper = e["upper95"].get<double>();
  EXPECT_EQ(Saa("gate " + file + " --avoider none --max-collision-rate " + std::to_string(upper * 1.01)).exit_code, 0);
  const auto fail = Saa("gate " + file + " --avoider none --max-collision-rate " + std::to_string(upper * 0.99));
  EXPECT_EQ(fail.exit_code, 1) << fail.output;
  EXPECT_NE(fail.output.find("gate FAIL"), std::string::npos) << fail.output;
  EXPECT_EQ(Saa("gate " + file + " --avoider guidance --max-collision-rate 0.5").exit_code, 2);
  json broken = e;
  broken["p"] = 1.5;
  const std::string bad = saa::testing::WriteTemp("broken_estimate.json", broken.dump());
  const auto r = Saa("gate " + bad + " --avoider none --max-collision-rate 0.5");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("/p: must lie in [0, 1]"), std::string::npos) << r.output;
}

TEST(SaaEstimate, ADivergingRunIsACountedCollisionNeverADroppedSample) {
  json campaign = json::parse(Slurp(kNominal));
  campaign["campaign"]["inject_divergence"] = {1, 4};
  const std::string config = saa::testing::WriteTemp("diverging_nominal.json", campaign.dump());
  const std::string out = ::testing::TempDir() + "/diverging.json";
  const auto r = Saa("estimate " + config + " --avoider none --method mc --max-runs 8 --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 diverged and 0 failed run(s), each counted as a collision"), std::string::npos) << r.output;
  const json e = json::parse(Slurp(out));
  EXPECT_EQ(e["diverged"], 2);
  EXPECT_EQ(e["runs"], 8);
  EXPECT_GE(e["failures"].get<int>(), 2);
  EXPECT_FALSE(e["reliable"].get<bool>());
  EXPECT_EQ(e["aggregate"]["diverged"], 2);
  // The two diverged runs are the worst kept, with no score and their outcome.
  EXPECT_TRUE(e["worst"][0]["score"].is_null());
  EXPECT_EQ(e["worst"][0]["outcome"], "diverged");
  EXPECT_EQ(e["worst"][1]["outcome"], "diverged");
}

TEST(SaaEstimate, BadArgumentsAreRefusedBeforeAnyRun) {
  const std::string out = ::testing::TempDir() + "/never.json";
  std::filesystem::remove(out);
  for (const std::string& args : {std::string("--avoider none --method is"), std::string("--avoider nobody"),
                                  std::string("--avoider none --method ams --particles 10 --kill 10"),
                                  std::string("--avoider none,guidance")}) {
    const auto r = Saa("estimate " + kNominal + " --out " + out + " " + args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  }
}

}  // namespace
