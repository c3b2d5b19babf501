// saa falsify end to end, on the shipped nominal model.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "testing/files.h"
#include "testing/saa_cli.h"

namespace {

using nlohmann::json;
using saa::testing::Saa;
using saa::testing::Slurp;

const std::string kNominal = std::string(SAA_SOURCE_DIR) + "/configs/campaign_nominal.json";

json Falsify(const std::string& name, const std::string& args) {
  const std::string out = ::testing::TempDir() + "/" + name + ".json";
  const auto r = Saa("falsify " + kNominal + " --out " + out + " " + args);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return r.exit_code == 0 ? json::parse(Slurp(out)) : json();
}

// Replays a kept encounter with `avoider` and returns its min R_d. Files are named after the
// test and a counter: ctest runs the tests of this binary in parallel, in one TempDir.
double Replay(const json& config, const std::string& avoider) {
  static int calls = 0;
  const std::string stem = std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
                           std::to_string(++calls);
  const std::string file = saa::testing::WriteTemp(stem + ".json", config.dump());
  const std::string summary = ::testing::TempDir() + "/" + stem + "_summary.json";
  const auto r = Saa("replay " + file + " --avoider " + avoider + " --json " + summary);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const json s = json::parse(Slurp(summary));
  return s["min_rd_m"].is_number() ? s["min_rd_m"].get<double>() : NAN;
}

TEST(SaaFalsify, FindsACollisionOfThePilotAloneAndReplaysEveryKeptEncounterToItsScore) {
  const json f = Falsify("falsify_none", "--avoider none --budget 160 --keep 4 --seed 3");
  ASSERT_FALSE(f.is_null());
  EXPECT_EQ(f["schema"], "saa.falsify");
  EXPECT_EQ(f["runs"], 160);
  ASSERT_EQ(f["worst"].size(), 4u);
  EXPECT_LT(f["worst"][0]["score"].get<double>(), 0.0);
  for (const json& w : f["worst"]) EXPECT_EQ(Replay(w["config"], "none"), w["score"].get<double>()) << "rank " << w["rank"];
  // The convergence curve is the running best, ending at the best kept.
  const json& curve = f["curve"]["best_objective"];
  for (std::size_t i = 1; i < curve.size(); ++i) EXPECT_LE(curve[i].get<double>(), curve[i - 1].get<double>());
  EXPECT_EQ(curve.back(), f["worst"][0]["objective"]);
}

TEST(SaaFalsifyStatistical, AgainstGuidanceTheSearchBeatsRandomDrawsOfTheSameBudget) {
  // Two instances of 400 evaluations each: CRS2's population of 2 (D + 1) ≈ 150 gets a few
  // generations. Random draws from p are the baseline.
  double search = 0.0, random = 0.0;
  for (int seed = 1; seed <= 2; ++seed) {
    const std::string common = " --avoider guidance --budget 800 --starts 2 --keep 2 --seed " + std::to_string(seed);
    const json s = Falsify("guidance_crs2", "--method crs2" + common), r = Falsify("guidance_random", "--method random" + common);
    ASSERT_FALSE(s.is_null() || r.is_null());
    search += s["best_objective"].get<double>(), random += r["best_objective"].get<double>();
    for (const json& w : s["worst"]) EXPECT_EQ(Replay(w["config"], "guidance"), w["score"].get<double>());
  }
  EXPECT_LT(search, random);
}

TEST(SaaFalsify, ADifferentialSearchKeepsOnlyWhatReplaysConfirm) {
  const json f = Falsify("differential", "--differential none,guidance --budget 60 --keep 3 --seed 5");
  ASSERT_FALSE(f.is_null());
  EXPECT_TRUE(f["differential"].get<bool>());
  for (const json& w : f["worst"]) {
    const double a = Replay(w["config"], "none"), b = Replay(w["config"], "guidance");
    EXPECT_EQ(a, w["scores"]["none"].get<double>());
    EXPECT_EQ(b, w["scores"]["guidance"].get<double>());
    EXPECT_EQ(w["objective"].get<double>(), a >= 0.0 ? a : a - b);
  }
  // The best found has A (the pilot alone) colliding and B (guidance) passing.
  EXPECT_LT(f["worst"][0]["scores"]["none"].get<double>(), 0.0);
  EXPECT_GT(f["worst"][0]["scores"]["guidance"].get<double>(), 0.0);
}

TEST(SaaFalsifyStatistical, ADifferentialSearchOfGuidanceAgainstMpcKeepsOnlyWhatReplaysConfirm) {
  const json f = Falsify("differential_mpc", "--differential guidance,mpc --budget 8 --starts 2 --keep 2 --seed 6");
  ASSERT_FALSE(f.is_null());
  ASSERT_EQ(f["worst"].size(), 2u);
  for (const json& w : f["worst"]) {
    EXPECT_EQ(Replay(w["config"], "guidance"), w["scores"]["guidance"].get<double>());
    EXPECT_EQ(Replay(w["config"], "mpc"), w["scores"]["mpc"].get<double>());
  }
}

TEST(SaaFalsify, ADensityFloorPenalisesImplausibleEncounters) {
  const json f = Falsify("density", "--avoider none --budget 80 --keep 5 --min-log-density -40 --density-penalty 2 --seed 4");
  ASSERT_FALSE(f.is_null());
  for (const json& w : f["worst"]) {
    const double score = w["score"].get<double>(), log_p = w["log_p"].get<double>();
    EXPECT_NEAR(w["objective"].get<double>(), score + (log_p < -40 ? 2.0 * (-40 - log_p) : 0.0), 1e-9);
  }
}

TEST(SaaFalsify, OnThePaperScenarioFamilyItFindsThePilotsCollisionAndGuidancesLowestMargin) {
  // The paper's scenario with object 2's speed (0.5–4 m/s) and heading (any) varied.
  const std::string family = std::string(SAA_SOURCE_DIR) + "/configs/family_paper_object2.json";
  const std::string out = ::testing::TempDir() + "/family.json";
  for (const char* avoider : {"none", "guidance"}) {
    const auto r = Saa("falsify " + family + " --avoider " + avoider + " --budget 100 --starts 2 --keep 3 --out " + out);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json f = json::parse(Slurp(out));
    ASSERT_EQ(f["model"]["components"], 2);
    if (std::string(avoider) == "none") {
      EXPECT_LT(f["worst"][0]["score"].get<double>(), 0.0);
    }
    for (const json& w : f["worst"]) {
      EXPECT_EQ(Replay(w["config"], avoider), w["score"].get<double>()) << avoider;
      EXPECT_GE(w["x"]["objects[1].speed_mps"].get<double>(), 0.5);
      EXPECT_LE(w["x"]["objects[1].speed_mps"].get<double>(), 4.0);
      // Only object 2's velocity differs from the paper's.
      EXPECT_EQ(w["config"]["scenario"]["objects"][0]["velocity_mps"], json::array({-3.0, 1.0}));
      EXPECT_EQ(w["config"]["scenario"]["objects"][1]["position_m"], json::array({30.0, 30.0}));
    }
  }
}

TEST(SaaFalsify, TheSameSeedGivesTheSameReportForOneOrTwoThreads) {
  json one = Falsify("falsify_threads1", "--avoider guidance --budget 48 --starts 3 --seed 9 --threads 1");
  json two = Falsify("falsify_threads2", "--avoider guidance --budget 48 --starts 3 --seed 9 --threads 2");
  ASSERT_FALSE(one.is_null() || two.is_null());
  for (json* j : {&one, &two}) j->erase("threads"), j->erase("wall_time_s");
  EXPECT_EQ(one, two);
}

TEST(SaaFalsify, BadArgumentsAreRefusedBeforeAnyRun) {
  const std::string out = ::testing::TempDir() + "/never_falsified.json";
  std::filesystem::remove(out);
  for (const std::string& args : {std::string(""), std::string("--avoider none --differential none,guidance"),
                                  std::string("--differential guidance,guidance"), std::string("--differential guidance"),
                                  std::string("--avoider none --method annealing"), std::string("--avoider nobody")}) {
    const auto r = Saa("falsify " + kNominal + " --out " + out + " " + args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  }
}

}  // namespace
