// End-to-end tests of the saa binary: exit codes, messages, and the files it writes.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/reports.h"
#include "testing/saa_cli.h"

namespace {

using saa::testing::Result;
using saa::testing::Saa;
using saa::testing::Slurp;
using saa::testing::WriteTemp;

TEST(SaaCli, ReplayOfPaperScenarioReportsTheCollisionAndWritesFiles) {
  const std::string trace = ::testing::TempDir() + "/trace.csv", summary = ::testing::TempDir() + "/summary.json";
  std::remove(trace.c_str());
  std::remove(summary.c_str());
  const Result r = Saa(std::string("replay ") + SAA_SOURCE_DIR "/configs/paper_two_objects.json --trace " + trace +
                       " --json " + summary);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("collision: yes, first at t = 7.50"), std::string::npos) << r.output;

  const nlohmann::json j = nlohmann::json::parse(Slurp(summary));
  EXPECT_EQ(j["schema"], "saa.replay");
  EXPECT_EQ(j["collision"], true);
  EXPECT_LT(j["min_rd_m"].get<double>(), 0.0);
  EXPECT_NEAR(j["max_speed_mps"].get<double>(), 1.0, 1e-6);
  ASSERT_EQ(j["objects"].size(), 2u);
  EXPECT_NEAR(j["objects"][0]["t_min_rd_s"].get<double>(), 7.647, 0.002);
  EXPECT_GT(j["objects"][1]["min_rd_m"].get<double>(), 15.0);
  EXPECT_EQ(j["config"]["scenario"]["objects"].size(), 2u);

  const std::string csv = Slurp(trace);
  std::istringstream lines(csv);
  std::string header, first, line, last;
  std::getline(lines, header);
  std::getline(lines, first);
  int rows = 1;
  while (std::getline(lines, line)) last = line, ++rows;
  EXPECT_EQ(rows, 3001);  // 30 s at 100 Hz, both ends included
  EXPECT_EQ(header.rfind("t_s,x_m,y_m,z_m,vx_mps", 0), 0u);
  EXPECT_NE(header.find(",rd1_m,rd2_m"), std::string::npos);
  EXPECT_EQ(first.rfind("0.000000,", 0), 0u);
  EXPECT_EQ(last.rfind("30.000000,", 0), 0u);
}

TEST(SaaCli, ReplayWithGuidanceAvoidsAndReportsTheTimeline) {
  const std::string summary = ::testing::TempDir() + "/guidance.json";
  const Result r = Saa("replay --avoider guidance --perception ground_truth --json " + summary);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("avoider guidance, ground_truth perception"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("3.115 s  mode AVOID"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("collision: no"), std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(Slurp(summary));
  EXPECT_EQ(j["avoider"], "guidance");
  EXPECT_EQ(j["collision"], false);
  ASSERT_FALSE(j["events"].empty());
  const nlohmann::json& first = j["events"][0];
  EXPECT_EQ(first["type"], "zone");
  EXPECT_EQ(first["object"], 1);
  EXPECT_EQ(first["zone"], "D");
  bool mode_event = false;
  for (const auto& e : j["events"]) {
    if (e["type"] == "mode") {
      mode_event = true;
      EXPECT_FALSE(e.contains("object"));
      EXPECT_TRUE(e["mode"] == "PILOT" || e["mode"] == "AVOID" || e["mode"] == "COAST");
    }
  }
  EXPECT_TRUE(mode_event);
  EXPECT_GT(j["avoidance"]["solves"].get<int>(), 100);
  EXPECT_EQ(j["avoidance"]["solver_fallbacks"], 0);
}

TEST(SaaCli, UnknownAvoiderIsABadInputListingTheValidOnes) {
  const Result r = Saa("replay --avoider guidnace");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown avoider; valid: none, guidance"), std::string::npos) << r.output;
  EXPECT_EQ(Saa("replay --perception radar").exit_code, 2);
  const std::string path = WriteTemp("bad_guidance.json", R"({"avoider": {"guidance": {"zeta": 3}}})");
  const Result v = Saa("validate " + path);
  EXPECT_EQ(v.exit_code, 2) << v.output;
  EXPECT_NE(v.output.find("/avoider/guidance/zeta: unknown key; did you mean \"eta\"?"), std::string::npos) << v.output;
}

TEST(SaaCli, CampaignGateAndCompareExitCodes) {
  const std::string report = ::testing::TempDir() + "/cli_report.json";
  const Result r = Saa("campaign --encounters 24 --threads 2 --perception ground_truth --out " + report);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("guidance"), std::string::npos) << r.output;
  const nlohmann::json j = nlohmann::json::parse(Slurp(report));
  EXPECT_EQ(j["schema"], "saa.report");
  EXPECT_EQ(j["encounters"], 24);
  const auto k = j["avoiders"]["none"]["collisions"].get<int>();
  ASSERT_GT(k, 5);  // the default distribution is dangerous for the pilot alone
  // The pilot alone cannot pass a 1 % gate; with no limit at all (rate 1) anything passes.
  EXPECT_EQ(Saa("gate " + report + " --avoider none --max-collision-rate 0.01").exit_code, 1);
  EXPECT_EQ(Saa("gate " + report + " --avoider none --max-collision-rate 1").exit_code, 0);
  const Result g = Saa("gate " + report + " --avoider guidance --max-collision-rate 0.5");
  EXPECT_EQ(g.exit_code, 0) << g.output;
  EXPECT_NE(g.output.find("gate PASS: guidance"), std::string::npos) << g.output;
  // Paired comparison inside one report: guidance is significantly better than none …
  const Result better = Saa("compare " + report + " " + report + " --base-avoider none --avoider guidance --require-better");
  EXPECT_EQ(better.exit_code, 0) << better.output;
  EXPECT_NE(better.output.find("paired, exact McNemar"), std::string::npos) << better.output;
  // Both sides' causes follow the verdict, as the report counts them.
  EXPECT_NE(better.output.find("BASE none"), std::string::npos) << better.output;
  EXPECT_NE(better.output.find("NEW guidance"), std::string::npos) << better.output;
  const nlohmann::json& none_avoider = j["avoiders"]["none"]["causes"]["avoider"];
  const std::string cell =
      std::to_string(none_avoider["collisions"].get<int>()) + "/" + std::to_string(none_avoider["near_misses"].get<int>());
  const std::size_t row = better.output.find("\navoider ");
  ASSERT_NE(row, std::string::npos) << better.output;
  EXPECT_NE(better.output.substr(row, better.output.find('\n', row + 1) - row).find(" " + cell + " "), std::string::npos)
      << better.output;
  EXPECT_NE(r.output.find("cause (coll/near)"), std::string::npos) << r.output;
  // … and none is significantly worse than guidance.
  EXPECT_EQ(Saa("compare " + report + " " + report + " --base-avoider guidance --avoider none").exit_code, 1);
  EXPECT_EQ(Saa("gate " + report + " --avoider mpc --max-collision-rate 0.1").exit_code, 2);  // not flown
  // A verdict that cannot be printed is no verdict: exit 3, never the 1 of "the gate failed"
  // (nor the 0 of a pass), so CI can tell a failed gate from a broken pipe.
  for (const std::string rate : {"0.01", "1"}) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    ::close(fds[0]);
    saa::testing::Background gate({"gate", report, "--avoider", "none", "--max-collision-rate", rate}, "gate_epipe", fds[1]);
    ::close(fds[1]);
    EXPECT_EQ(gate.Wait(), 3) << "rate " << rate << ": " << gate.err();
  }
}

TEST(SaaCli, ACheckThatCannotWriteItsVerdictIsNoFailedCheck) {
  // The pilot alone fails the avoider contract (exit 1), but a --json that cannot be written is
  // a run-time failure found before any check (exit 3).
  EXPECT_EQ(Saa("check-avoider none").exit_code, 1);
  const Result r = Saa("check-avoider none --json /nonexistent-dir/check.json");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_EQ(r.output.find("FAILS"), std::string::npos) << "no check ran: " << r.output;
}

using saa::testing::Comparable;

// The default campaign's first encounters, every fast avoider, against the digest of their
// records as a gcc build for the x86-64 baseline flies them (solve times, the one measured
// field, left out). A build for AVX2 (SAA_SIMD), or with clang and the sanitizers (the asan
// preset), must give the same bits: this fails if a build contracts a multiply and an add into
// an FMA or reorders a sum. It also fails on any change to a result, which must then be shown
// and the digest renewed (sort the normalised lines below and `sha256sum` them).
TEST(SaaCli, TheDefaultCampaignFliesToTheReferenceBitsOnEveryBuild) {
  const std::string dir = saa::testing::FreshDir("reference_bits");
  const std::string records = dir + "/records.jsonl", normalised = dir + "/normalised.jsonl";
  const Result r = Saa("campaign --encounters 24 --threads 2 --avoiders none,guidance,field,velocity_limit,vo --records " +
                       records + " --out " + dir + "/report.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::vector<std::string> lines;
  for (const std::string& line : saa::testing::Lines(records)) {
    nlohmann::json j = nlohmann::json::parse(line);
    j.erase("solve_time_mean_us");
    j.erase("solve_time_max_us");
    lines.push_back(j.dump());
  }
  ASSERT_EQ(lines.size(), 120u);
  std::sort(lines.begin(), lines.end());
  std::string text;
  for (const std::string& line : lines) text += line + "\n";
  std::ofstream(normalised) << text;
  const Result digest = saa::testing::Shell("sha256sum < " + normalised);
  ASSERT_EQ(digest.exit_code, 0);
  EXPECT_EQ(digest.output.substr(0, 64), "37f49f1269f6c688157a7d5333894bfc7e7cfdbd8166ea41ef582de9f9731300") << "the records:\n"
                                                                                                             << text;
}

TEST(SaaCli, CampaignKilledWithSigkillResumesToTheUninterruptedReport) {
  const std::string dir = ::testing::TempDir();
  const std::string config = WriteTemp("kill_campaign.json", R"({"campaign": {"encounters": 48, "block_size": 4,
      "avoiders": ["none", "guidance"], "distribution": {"duration_s": 20}}})");
  const std::string journal = dir + "/kill.journal", killed = dir + "/kill_report.json", whole = dir + "/whole_report.json";
  std::remove(journal.c_str());
  // Run in the background and kill -9 it once the journal holds the header and one block.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl(SAA_BINARY, SAA_BINARY, "campaign", config.c_str(), "--threads", "1", "--journal", journal.c_str(), "--out",
          killed.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  bool mid_run = false;
  for (int i = 0; i < 12000 && !mid_run; ++i) {  // up to a minute: sanitizer builds are slow
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    std::istringstream lines(Slurp(journal));
    int n = 0;
    for (std::string line; std::getline(lines, line);) ++n;
    mid_run = n >= 2;
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(mid_run) << "the campaign never journaled a block";
  ASSERT_TRUE(WIFSIGNALED(status)) << "the campaign finished before it could be killed";
  const Result resumed = Saa("campaign " + config + " --threads 2 --journal " + journal + " --resume --out " + killed);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find("from the journal"), std::string::npos);
  const Result clean = Saa("campaign " + config + " --threads 2 --out " + whole);
  ASSERT_EQ(clean.exit_code, 0) << clean.output;
  EXPECT_EQ(Comparable(nlohmann::json::parse(Slurp(killed))), Comparable(nlohmann::json::parse(Slurp(whole))));
}

// A journal begun by another build of saa: --resume refuses it (exit 2, naming both builds),
// --allow-other-build resumes it, says so, and the report names both builds; the estimate's too.
TEST(SaaCli, AJournalOfAnotherBuildResumesOnlyWhenAllowedAndTheReportNamesBoth) {
  const std::string dir = ::testing::TempDir();
  const std::string config =
      WriteTemp("other_build.json", R"({"perception": {"mode": "ground_truth"}, "campaign": {"encounters": 8,
      "block_size": 4, "avoiders": ["none", "field"], "distribution": {"duration_s": 6}}})");
  const auto as_other_build = [](const std::string& path) {
    std::istringstream in(Slurp(path));
    std::string header, rest, line;
    std::getline(in, header);
    while (std::getline(in, line)) rest += line + "\n";
    nlohmann::ordered_json h = nlohmann::ordered_json::parse(header);
    h["tool_commit"] = "0123456789ab";
    std::ofstream(path, std::ios::trunc) << h.dump() << "\n" << rest;
  };
  for (const std::string& command :
       {"campaign " + config + " --stop-after 4", "estimate " + config + " --avoider field --method mc --max-runs 8"}) {
    const std::string journal = dir + "/cli_other_build.journal", out = dir + "/cli_other_build_report.json";
    std::remove(journal.c_str());
    std::remove(out.c_str());
    const Result first = Saa(command + " --journal " + journal + " --out " + out);
    ASSERT_EQ(first.exit_code, 0) << first.output;
    as_other_build(journal);
    std::remove(out.c_str());
    const Result refused = Saa(command + " --journal " + journal + " --resume --out " + out);
    EXPECT_EQ(refused.exit_code, 2) << refused.output;
    EXPECT_NE(refused.output.find("(commit 0123456789ab), and this is saa "),
              std::string::npos)
        << refused.output;
    EXPECT_NE(refused.output.find("add --allow-other-build"), std::string::npos) << refused.output;
    EXPECT_FALSE(std::filesystem::exists(out));
    const Result mixed = Saa(command + " --journal " + journal + " --resume --allow-other-build --out " + out);
    ASSERT_EQ(mixed.exit_code, 0) << mixed.output;
    EXPECT_NE(mixed.output.find("(--allow-other-build), and the report names every build"), std::string::npos) << mixed.output;
    const nlohmann::json report = nlohmann::json::parse(Slurp(out));
    ASSERT_TRUE(report.contains("builds")) << command;
    ASSERT_EQ(report["builds"].size(), 2u);
    EXPECT_EQ(report["builds"][0]["tool_commit"], "0123456789ab");
    EXPECT_EQ(report["builds"][1]["tool_commit"], report["tool_commit"]);
  }
  EXPECT_EQ(Saa("campaign " + config + " --allow-other-build").exit_code, 2) << "the flag needs --resume";
}

TEST(SaaCli, SampleReplaysACampaignEncounter) {
  const std::string config = ::testing::TempDir() + "/encounter5.json";
  const Result s = Saa("sample --encounter 5");
  ASSERT_EQ(s.exit_code, 0) << s.output;
  std::ofstream(config) << s.output;
  const Result r = Saa("replay " + config + " --avoider guidance");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("avoider guidance"), std::string::npos) << r.output;
}

TEST(SaaCli, ReplayWithoutConfigRunsTheBuiltInDefault) {
  const Result r = Saa("replay");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("built-in default"), std::string::npos);
  EXPECT_NE(r.output.find("COLLISION"), std::string::npos);
}

TEST(SaaCli, BadConfigsExitWithCode2AndNameTheJsonPath) {
  const struct {
    const char* json;
    const char* expected;
  } cases[] = {
      {R"({"scenario": {"duraton_s": 30}})", "/scenario/duraton_s: unknown key; did you mean \"duration_s\"?"},
      {R"({"scenario": {"duration_s": "long"}})", "/scenario/duration_s = \"long\": must be a number"},
      {R"({"zones": {"gamma3_m": 40}})", "/zones/gamma2_m = 21.5: must be > gamma3_m = 40"},
      {R"({"scenario": {"objects": [{"radius_m": -2}]}})", "/scenario/objects/0/radius_m = -2: must be > 0"},
      {R"({"zones": )", "invalid JSON"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string path = WriteTemp("bad" + std::to_string(i++) + ".json", c.json);
    for (const std::string verb : {"validate ", "replay "}) {
      const Result r = Saa(verb + path);
      EXPECT_EQ(r.exit_code, 2) << verb << c.json << "\n" << r.output;
      EXPECT_NE(r.output.find(path + ": "), std::string::npos) << r.output;
      EXPECT_NE(r.output.find(c.expected), std::string::npos) << r.output;
      EXPECT_EQ(r.output.find("simulated"), std::string::npos) << "work was done before the error";
    }
  }
}

TEST(SaaCli, ValidateAcceptsGoodConfigs) {
  const Result r = Saa(std::string("validate ") + SAA_SOURCE_DIR "/configs/paper_two_objects.json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(": ok"), std::string::npos);
}

TEST(SaaCli, DefaultsPrintsACompleteConfigThatValidates) {
  const Result r = Saa("defaults");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  for (const char* section : {"sim", "vehicle", "control", "scenario", "zones", "perception", "evaluation", "supervisor",
                              "avoider"}) {
    EXPECT_TRUE(j.contains(section)) << section;
  }
  EXPECT_EQ(j["avoider"]["guidance"]["zeta_over_eta"], 6.25);  // every avoider's knobs are listed
  EXPECT_EQ(j["zones"]["gamma3_m"], 11.5);
  const Result v = Saa("validate " + WriteTemp("defaults.json", r.output));
  EXPECT_EQ(v.exit_code, 0) << v.output;
}

TEST(SaaCli, UsageErrorsExitWithCode2) {
  EXPECT_EQ(Saa("").exit_code, 2);
  EXPECT_EQ(Saa("fly").exit_code, 2);
  EXPECT_EQ(Saa("replay /nonexistent/config.json").exit_code, 2);
  EXPECT_EQ(Saa("--help").exit_code, 0);
}

TEST(SaaCli, UnwritableOutputIsARunTimeFailure) {
  const Result r = Saa("replay --json /nonexistent-dir/summary.json");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("/nonexistent-dir/summary.json"), std::string::npos) << r.output;
}

}  // namespace
