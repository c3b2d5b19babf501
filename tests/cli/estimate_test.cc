// saa estimate end to end, on the shipped nominal model.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "testing/files.h"
#include "testing/saa_cli.h"

namespace {

using saa::testing::Lines;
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

TEST(SaaEstimateStatistical, TheFourMethodsAgreeOnThePilotAloneUnderTheNominalModel) {
  // p is a few per cent here, so naive Monte Carlo is cheap and the reference.
  const json mc = Estimate("none_mc", "--avoider none --method mc --relative-error 0.12 --max-runs 6000 --seed 3");
  const json ce = Estimate("none_ce", "--avoider none --method ce --relative-error 0.12 --ce-samples 500 --max-runs 8000 --seed 4");
  const json ams =
      Estimate("none_ams", "--avoider none --method ams --relative-error 0.15 --particles 150 --kill 15 --moves 3 --max-runs 12000 --seed 5");
  const json mix = Estimate("none_mixture", "--avoider none --method mixture --relative-error 0.12 --max-runs 8000 --seed 6");
  ASSERT_FALSE(mc.is_null() || ce.is_null() || ams.is_null() || mix.is_null());
  const double p = mc["p"].get<double>();
  EXPECT_GT(p, 0.01);
  EXPECT_LT(p, 0.06);  // the calibration docs/estimate.md states: the pilot alone collides in 1–5 %
  for (const json* e : {&mc, &ce, &ams, &mix}) {
    SCOPED_TRACE((*e)["method"].get<std::string>());
    EXPECT_EQ((*e)["schema"], "saa.estimate");
    EXPECT_TRUE((*e)["target_reached"].get<bool>());
    // Each pair of 95 % intervals overlaps.
    for (const json* f : {&mc, &ce, &ams, &mix}) {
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
  // The mixture's components: the prior first, at the defensive share, then failure modes named
  // by the critical object's slot; their shares of p add up to 1, as their weights do.
  ASSERT_GE(mix["components"].size(), 2u);
  EXPECT_EQ(mix["components"][0]["mode"], "prior");
  EXPECT_DOUBLE_EQ(mix["components"][0]["weight"].get<double>(), 0.2);
  double weights = 0.0, shares = 0.0;
  std::uint64_t final_runs = 0;
  for (const json& k : mix["components"]) {
    weights += k["weight"].get<double>(), shares += k["failure_share"].get<double>();
    final_runs += k["runs"].get<std::uint64_t>();
    const std::string mode = k["mode"].get<std::string>();
    if (mode != "prior") {
      EXPECT_TRUE(mode.rfind("moving[", 0) == 0 || mode.rfind("static[", 0) == 0) << mode;
    }
  }
  EXPECT_NEAR(weights, 1.0, 1e-9);
  EXPECT_NEAR(shares, 1.0, 1e-9);
  EXPECT_EQ(final_runs, mix["stages"].back()["runs"].get<std::uint64_t>());
  EXPECT_NEAR(mix["aggregate"]["weighted"]["collision_rate"].get<double>(), mix["p"].get<double>(), 1e-12);
  EXPECT_TRUE(mc["components"].empty());
  // Causes under the nominal model: ce's weighted per-cause rates add up to its p, and each
  // cause's share of the collisions agrees with naive Monte Carlo's within sampling error.
  double total = 0.0;
  for (const auto& [cause, c] : ce["aggregate"]["causes"].items()) total += c["weighted"]["collision_rate"].get<double>();
  EXPECT_NEAR(total, ce["p"].get<double>(), 1e-12);
  const double mc_collisions = static_cast<double>(mc["aggregate"]["collisions"].get<std::uint64_t>() +
                                                   mc["aggregate"]["failed_runs"].get<std::uint64_t>());
  int compared = 0;
  for (const auto& [cause, c] : mc["aggregate"]["causes"].items()) {
    const double n = static_cast<double>(c["collisions"].get<std::uint64_t>());
    if (n < 20.0) continue;
    const double share = n / mc_collisions;
    const json& weighted = ce["aggregate"]["causes"].value(cause, json::object());
    const double ce_share = weighted.empty() ? 0.0 : weighted["weighted"]["collision_rate"].get<double>() / ce["p"].get<double>();
    // Binomial standard error of mc's share, times √2 for ce's own (as large, if no smaller): 3 sigma.
    const double se = std::sqrt(share * (1.0 - share) / mc_collisions);
    EXPECT_NEAR(ce_share, share, 3.0 * std::sqrt(2.0) * se + 0.02) << cause;
    ++compared;
  }
  EXPECT_GE(compared, 1);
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
  for (const char* method : {"ce --ce-samples 60", "ams --particles 30 --kill 3 --moves 2", "mixture --mixture-samples 60"}) {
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
  // An estimate its own report distrusts: the gate fails (exit 1, the verdict) naming the
  // warning, whatever the bound, unless the user accepts it on the command line.
  json warned = e;
  warned["reliable"] = false, warned["warnings"] = {"unreliable importance sampling: ESS 2.0"};
  const std::string distrusted = saa::testing::WriteTemp("warned_estimate.json", warned.dump());
  const auto refused = Saa("gate " + distrusted + " --avoider none --max-collision-rate 1");
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_NE(refused.output.find("gate FAIL"), std::string::npos) << refused.output;
  EXPECT_NE(refused.output.find("unreliable importance sampling: ESS 2.0"), std::string::npos) << refused.output;
  const auto accepted = Saa("gate " + distrusted + " --avoider none --max-collision-rate 1 --accept-unreliable");
  EXPECT_EQ(accepted.exit_code, 0) << accepted.output;
  EXPECT_NE(accepted.output.find("passed although the estimate warns (--accept-unreliable)"), std::string::npos)
      << accepted.output;
}

TEST(SaaEstimate, NoFailureAtAllStillGivesATrustedExactBound) {
  // Naive Monte Carlo without a failure: p is only bounded above, and that bound is exact
  // (1 - 0.05^(1/n)), so the estimate stays reliable and the gate reads it.
  const json e = Estimate("no_failure", "--avoider guidance --method mc --max-runs 12 --seed 3");
  ASSERT_EQ(e["failures"], 0) << "the guidance law collided in these runs: pick runs it survives";
  EXPECT_TRUE(e["reliable"].get<bool>()) << e["warnings"];
  ASSERT_EQ(e["notes"].size(), 1u);
  EXPECT_EQ(e["notes"][0], "no failure in 12 runs: p is only bounded above");
  EXPECT_NEAR(e["upper95"].get<double>(), 1.0 - std::pow(0.05, 1.0 / 12.0), 1e-12);
  const std::string file = ::testing::TempDir() + "/no_failure.json";
  EXPECT_EQ(Saa("gate " + file + " --avoider guidance --max-collision-rate 0.23").exit_code, 0);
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
  for (const std::string& args :
       {std::string("--avoider none --method is"), std::string("--avoider nobody"),
        std::string("--avoider none --method ams --particles 10 --kill 10"), std::string("--avoider none,guidance"),
        std::string("--avoider none --method mixture --defensive 1"),
        std::string("--avoider none --method mixture --mixture-samples 5")}) {
    const auto r = Saa("estimate " + kNominal + " --out " + out + " " + args);
    EXPECT_EQ(r.exit_code, 2) << args << ": " << r.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  }
}

// An estimate's report without its wall-clock measurements.
json Timeless(json j) {
  j.erase("threads"), j.erase("wall_time_s");
  if (j["aggregate"].is_object()) j["aggregate"].erase("solve_time_us");
  return j;
}

// Each method, its journal cut after some of its batches and a torn line added, resumes to the
// report of an estimate flown without a journal, reading every batch the journal kept.
TEST(SaaEstimate, AJournalCutAnywhereResumesToTheUninterruptedReport) {
  const std::string dir = saa::testing::FreshDir("estimate_journal");
  // mc scores batches of 500; ground-truth perception keeps its two batches quick.
  for (const std::string method :
       {"mc --max-runs 1000 --perception ground_truth", "ce --ce-samples 40 --max-runs 160",
        "ams --particles 20 --kill 2 --moves 1 --max-runs 120", "mixture --mixture-samples 40 --max-runs 160"}) {
    const std::string common = kNominal + " --avoider guidance --method " + method + " --seed 5 --threads 2";
    auto r = Saa("estimate " + common + " --out " + dir + "/plain.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const std::string journal = dir + "/e.journal";
    std::filesystem::remove(journal);
    r = Saa("estimate " + common + " --out " + dir + "/journaled.json --journal " + journal);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json plain = Timeless(json::parse(Slurp(dir + "/plain.json")));
    EXPECT_EQ(Timeless(json::parse(Slurp(dir + "/journaled.json"))), plain) << method;
    const std::vector<std::string> lines = Lines(journal);
    ASSERT_GE(lines.size(), 3u) << method << ": a header and at least two batches";
    // Keep the header and about half the batches (one at least), then half of the next line,
    // as a kill leaves it.
    const std::size_t kept = std::max<std::size_t>(2, lines.size() / 2);
    std::uint64_t kept_runs = 0;
    {
      std::ofstream cut(journal, std::ios::trunc);
      for (std::size_t i = 0; i < kept; ++i) {
        cut << lines[i] << "\n";
        if (i > 0) kept_runs += json::parse(lines[i])["runs"].size();
      }
      cut << lines[kept].substr(0, lines[kept].size() / 2);
    }
    r = Saa("estimate " + common + " --out " + dir + "/resumed.json --journal " + journal + " --resume");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("dropped a torn last line"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("journal: " + std::to_string(kept_runs) + " runs in " + std::to_string(kept - 1) + " batches"),
              std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("(" + std::to_string(kept_runs) + " from the journal)"), std::string::npos) << r.output;
    const json resumed = Timeless(json::parse(Slurp(dir + "/resumed.json")));
    for (const auto& [key, value] : plain.items()) EXPECT_EQ(value, resumed[key]) << method << ": /" << key;
    // The journal is whole again: every batch, each once (the runs flown again differ from the
    // first flight only in their measured solve times).
    const std::vector<std::string> again = Lines(journal);
    ASSERT_EQ(again.size(), lines.size()) << method;
    for (std::size_t i = 0; i < kept; ++i) EXPECT_EQ(again[i], lines[i]) << method << ": line " << i + 1;
    for (std::size_t i = kept; i < lines.size(); ++i) {
      const json a = json::parse(again[i]), b = json::parse(lines[i]);
      EXPECT_EQ(a["first"], b["first"]) << method << ": line " << i + 1;
      EXPECT_EQ(a["runs"].size(), b["runs"].size()) << method << ": line " << i + 1;
    }
  }
}

TEST(SaaEstimate, SigintStopsAtABatchAndTheResumeCommandFinishesTheEstimate) {
  const std::string dir = saa::testing::FreshDir("estimate_sigint");
  // Two batches of 500 runs, about 1.5 s each on the development VM at two threads.
  const std::vector<std::string> args = {
      "estimate",     kNominal,    "--avoider", "guidance",  "--method",         "mc",    "--max-runs",   "1000", "--perception",
      "ground_truth", "--threads", "2",         "--journal", dir + "/e.journal", "--out", dir + "/e.json"};
  saa::testing::Background run(args, "estimate_sigint");
  ASSERT_TRUE(saa::testing::WaitForLines(dir + "/e.journal", 2)) << "the estimate never journaled a batch";
  run.Signal(SIGINT);
  EXPECT_EQ(run.Wait(), 130) << run.out() << run.err();
  EXPECT_NE(run.err().find("saa: stopping: finishing the journal (signal again to quit at once)"), std::string::npos)
      << run.err();
  EXPECT_NE(run.err().find("saa: interrupted by SIGINT"), std::string::npos) << run.err();
  EXPECT_FALSE(std::filesystem::exists(dir + "/e.json")) << "an estimate cut short writes no report";
  EXPECT_EQ(saa::testing::Entries(dir), 1) << "only the journal: the report's temporary file was removed";
  const std::size_t batches = Lines(dir + "/e.journal").size() - 1;
  EXPECT_GE(batches, 1u);
  EXPECT_LT(batches, 2u) << "the signal came before the end";
  const std::string out = run.out();
  EXPECT_NE(out.find(std::to_string(500 * batches) + " runs in " + std::to_string(batches) + " batches are in the journal"),
            std::string::npos)
      << out;
  const std::size_t at = out.find("resume with: ");
  ASSERT_NE(at, std::string::npos) << out;
  const std::string command = out.substr(at + 13, out.find('\n', at) - at - 13);
  const auto resumed = saa::testing::Shell(command + " 2>&1");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("(" + std::to_string(500 * batches) + " from the journal)"), std::string::npos) << resumed.output;
  const json whole =
      Estimate("estimate_sigint_whole", "--avoider guidance --method mc --max-runs 1000 --perception ground_truth --threads 2");
  EXPECT_EQ(Timeless(json::parse(Slurp(dir + "/e.json"))), Timeless(whole));
}

TEST(SaaEstimate, AJournalOfAnotherEstimateOrNoneIsRefusedBeforeAnyRun) {
  const std::string dir = saa::testing::FreshDir("estimate_journal_refused");
  const std::string out = dir + "/never.json", journal = dir + "/e.journal";
  const std::string model = "estimate " + kNominal + " --avoider none --method ce --ce-samples 20 --max-runs 40";
  const std::string common = model + " --seed 3";
  auto r = Saa(common + " --out " + dir + "/first.json --journal " + journal);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string before = Slurp(journal);
  const auto refused = [&](const std::string& args, const std::string& message) {
    const auto rr = Saa(args + " --out " + out);
    EXPECT_EQ(rr.exit_code, 2) << args << ": " << rr.output;
    EXPECT_NE(rr.output.find(message), std::string::npos) << args << ": " << rr.output;
    EXPECT_FALSE(std::filesystem::exists(out)) << args;
  };
  refused(common + " --journal " + journal, "a journal is already there");
  refused("estimate " + kNominal + " --avoider none --method mc --max-runs 40 --seed 3 --journal " + journal + " --resume",
          journal + ": the journal of another estimate: /estimator/method: the journal's is \"ce\", this estimate's \"mc\"");
  refused(model + " --seed 4 --journal " + journal + " --resume", "the journal of another estimate: /campaign_hash");
  refused(common + " --journal " + dir + "/never.json", "--out and --journal name the same file");
  EXPECT_EQ(Slurp(journal), before) << "a refused journal is left as it was";
  // Its own estimate resumes it: every batch read back, none flown, the same report.
  r = Saa(common + " --out " + dir + "/again.json --journal " + journal + " --resume");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json first = json::parse(Slurp(dir + "/first.json"));
  EXPECT_NE(r.output.find("(" + std::to_string(first["runs"].get<std::uint64_t>()) + " from the journal)"), std::string::npos)
      << r.output;
  EXPECT_EQ(Timeless(json::parse(Slurp(dir + "/again.json"))), Timeless(first));
  EXPECT_EQ(Slurp(journal), before) << "nothing to append";
  // Not an estimate journal: garbage, a campaign's journal, a damaged batch in the middle.
  const std::string garbage = saa::testing::WriteTemp("estimate_garbage.journal", "not a journal\n");
  refused(common + " --journal " + garbage + " --resume", garbage + ": not a saa estimate journal");
  const std::string campaign_journal = dir + "/campaign.journal";
  ASSERT_EQ(Saa("campaign --encounters 4 --avoiders none --journal " + campaign_journal + " --out " + dir + "/c.json").exit_code,
            0);
  refused(common + " --journal " + campaign_journal + " --resume", "not a saa estimate journal");
  std::vector<std::string> lines = Lines(journal);
  ASSERT_GE(lines.size(), 3u);
  json batch = json::parse(lines[1]);
  batch["runs"][0] = "{\"record\": 7}";
  lines[1] = batch.dump();
  std::string damaged;
  for (const std::string& l : lines) damaged += l + "\n";
  const std::string damaged_path = saa::testing::WriteTemp("estimate_damaged.journal", damaged);
  refused(common + " --journal " + damaged_path + " --resume", damaged_path + ": line 2: /runs/0: not a run of this estimate");
}

}  // namespace
