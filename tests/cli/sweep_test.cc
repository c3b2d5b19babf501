// saa sweep end to end: a point that is the base campaign, paired points, shards merged,
// mpirun, a stop and resume, and bad axes, each held against what it must equal.

#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "testing/mpi.h"
#include "testing/reports.h"
#include "testing/saa_cli.h"

namespace {

using nlohmann::json;
using saa::testing::FreshDir;
using saa::testing::Result;
using saa::testing::Saa;
using saa::testing::Slurp;

// A small base campaign: 24 encounters of 8 s in blocks of 8, LIDAR perception.
std::string Base(const std::string& dir) {
  const std::string path = dir + "/base.json";
  std::ofstream(path) << R"({"campaign": {"encounters": 24, "block_size": 8, "avoiders": ["none", "guidance"],
                              "distribution": {"duration_s": 8.0}}})";
  return path;
}

// A sweep of the base over τ and the LIDAR's range: point 0 is the base itself.
std::string Sweep(const std::string& dir, const std::string& axes = R"(
      {"pointer": "/zones/ttc_threshold_s", "values": [4, 2]},
      {"name": "range", "pointer": "/perception/lidar/range_max_m", "values": [30, 12]})") {
  Base(dir);
  const std::string path = dir + "/sweep.json";
  std::ofstream(path) << R"({"description": "test", "sweep": {"campaign": "base.json", "avoiders": ["guidance"], "axes": [)" +
                             axes + "]}}";
  return path;
}

json Read(const std::string& path) { return json::parse(Slurp(path)); }

// A sweep document without what differs between runs of one sweep: wall times, threads and
// solve times.
json Comparable(json doc) {
  doc.erase("wall_time_s"), doc.erase("threads");
  for (json& p : doc["points"]) {
    if (p["report"].is_object()) p["report"] = saa::testing::Comparable(p["report"]);
  }
  return doc;
}

std::vector<json> Records(const std::string& path, int point = -1) { return saa::testing::ComparableRecords(path, point); }

TEST(SaaSweep, APointThatIsTheBaseCampaignFliesItsRecordsExactly) {
  const std::string dir = FreshDir("sweep_base");
  const std::string sweep = Sweep(dir);
  Result r = Saa("sweep " + sweep + " --threads 2 --out " + dir + "/sweep_report.json --records " + dir + "/sweep.jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("sweep: 4 points (grid: ttc_threshold_s (2 values) x range (2 values))"), std::string::npos)
      << r.output;
  r = Saa("campaign " + dir + "/base.json --threads 1 --out " + dir + "/base_report.json --records " + dir + "/base.jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_EQ(Records(dir + "/base.jsonl").size(), 48u);
  EXPECT_EQ(Records(dir + "/sweep.jsonl", 0), Records(dir + "/base.jsonl"));
  const json doc = Read(dir + "/sweep_report.json");
  EXPECT_EQ(doc["schema"], "saa.sweep");
  EXPECT_EQ(saa::testing::Comparable(doc["points"][0]["report"]), saa::testing::Comparable(Read(dir + "/base_report.json")));
  // Every other point is a campaign of its own too: its file, flown alone, gives its records.
  r = saa::testing::Shell(std::string(SAA_BINARY) + " sweep " + sweep + " --point-config 3 > " + dir + "/p3.json");
  ASSERT_EQ(r.exit_code, 0);
  r = Saa("campaign " + dir + "/p3.json --out " + dir + "/p3_report.json --records " + dir + "/p3.jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(Records(dir + "/sweep.jsonl", 3), Records(dir + "/p3.jsonl"));
  EXPECT_NE(Records(dir + "/sweep.jsonl", 3), Records(dir + "/sweep.jsonl", 0)) << "the axes change the flights";
}

TEST(SaaSweep, PointsArePairedOnTheSameEncounters) {
  const std::string dir = FreshDir("sweep_pairing");
  const std::string sweep = Sweep(dir, R"({"pointer": "/zones/gamma2_m", "values": [21.5, 21.5, 15]})");
  Result r = Saa("sweep " + sweep + " --threads 2 --out " + dir + "/r.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json doc = Read(dir + "/r.json");
  // Two points of the same config: the same metrics, and no discordant encounter between them.
  EXPECT_EQ(doc["points"][0]["metrics"], doc["points"][1]["metrics"]);
  for (const json& c : doc["comparisons"]) {
    if (c["from"] == 0 && c["to"] == 1) {
      EXPECT_EQ(c["only_from"], 0);
      EXPECT_EQ(c["only_to"], 0);
      EXPECT_EQ(c["mcnemar_p"], 1.0);
    }
  }
  // Every point's encounter k is the same encounter: the same geometry, pilot and noise seed.
  for (int point : {0, 2}) {
    r = saa::testing::Shell(std::string(SAA_BINARY) + " sweep " + sweep + " --point-config " + std::to_string(point) + " > " +
                            dir + "/p" + std::to_string(point) + ".json");
    ASSERT_EQ(r.exit_code, 0);
  }
  for (int k : {0, 7, 23}) {
    const auto sample = [&](int point) {
      const Result s = saa::testing::Shell(std::string(SAA_BINARY) + " sample " + dir + "/p" + std::to_string(point) +
                                           ".json --encounter " + std::to_string(k));
      EXPECT_EQ(s.exit_code, 0);
      const json j = json::parse(s.output);
      return json{{"scenario", j["scenario"]}, {"seed", j["sim"]["seed"]}, {"encounter", j["sim"]["encounter"]}};
    };
    EXPECT_EQ(sample(0), sample(2)) << "encounter " << k;
  }
  // The neighbours along the axis are compared with McNemar's exact test on their collisions.
  int compared = 0;
  for (const json& c : doc["comparisons"]) {
    compared += c["axis"] == "gamma2_m" && c["avoider"] == "guidance";
    EXPECT_LE(c["mcnemar_p"].get<double>(), 1.0);
  }
  EXPECT_EQ(compared, 2);
}

TEST(SaaSweep, ThreeShardsMergeIntoTheSingleProcessSweep) {
  const std::string dir = FreshDir("sweep_shards");
  const std::string sweep = Sweep(dir);
  Result r = Saa("sweep " + sweep + " --threads 2 --out " + dir + "/single.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string parts;
  for (int i = 0; i < 3; ++i) {
    const std::string part = dir + "/part" + std::to_string(i) + ".json";
    r = Saa("sweep " + sweep + " --threads 1 --shard " + std::to_string(i) + "/3 --out " + part);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_FALSE(Read(part)["complete"].get<bool>());
    parts += " " + part;
  }
  // Two parts are not the sweep: exit 2, nothing written.
  r = Saa("merge " + dir + "/part0.json " + dir + "/part2.json --out " + dir + "/two.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("are in no part"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/two.json"));
  r = Saa("merge" + parts + " --out " + dir + "/merged.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(Comparable(Read(dir + "/merged.json")), Comparable(Read(dir + "/single.json")));
  // A part of another sweep is refused.
  const std::string other = Sweep(FreshDir("sweep_shards_other"), R"({"pointer": "/zones/gamma2_m", "values": [21.5, 15]})");
  r = Saa("sweep " + other + " --shard 0/3 --out " + dir + "/other.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = Saa("merge " + dir + "/part1.json " + dir + "/part2.json " + dir + "/other.json --out " + dir + "/bad.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("not a part of the sweep"), std::string::npos) << r.output;
}

TEST(SaaSweep, ASweepStoppedBySigtermResumesToTheUninterruptedSweep) {
  const std::string dir = FreshDir("sweep_resume");
  const std::string sweep = Sweep(dir);
  Result r = Saa("sweep " + sweep + " --threads 2 --out " + dir + "/whole.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string journal = dir + "/sweep.journal";
  {
    saa::testing::Background run({"sweep", sweep, "--threads", "1", "--journal", journal, "--out", dir + "/stopped.json"},
                                 "sweep_stop");
    ASSERT_TRUE(saa::testing::WaitForLines(journal, 1 + 4)) << run.err();  // the header and four blocks
    run.Signal(SIGTERM);
    EXPECT_EQ(run.Wait(), 128 + SIGTERM) << run.err();
    EXPECT_NE(run.out().find("resume with: "), std::string::npos) << run.out();
  }
  const json stopped = Read(dir + "/stopped.json");
  EXPECT_FALSE(stopped["complete"].get<bool>());
  EXPECT_TRUE(stopped["interrupted"].get<bool>());
  const int journaled = saa::testing::LineCount(journal) - 1;
  EXPECT_LT(journaled, 12) << "stopped before the last point's last block";
  r = Saa("sweep " + sweep + " --threads 2 --journal " + journal + " --resume --out " + dir + "/resumed.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(" + std::to_string(journaled) + " blocks from the journal)"), std::string::npos) << r.output;
  EXPECT_EQ(Comparable(Read(dir + "/resumed.json")), Comparable(Read(dir + "/whole.json")));
  EXPECT_EQ(saa::testing::LineCount(journal), 1 + 12) << "every block journaled once";
  // The journal is this sweep's: another sweep refuses it before any work.
  const std::string other = Sweep(FreshDir("sweep_resume_other"), R"({"pointer": "/zones/gamma2_m", "values": [21.5, 15]})");
  r = Saa("sweep " + other + " --journal " + journal + " --resume --out " + dir + "/other.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("the journal of another sweep: /sweep_hash"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/other.json"));
}

TEST(SaaSweep, ABadAxisIsExitTwoWithNothingWritten) {
  const std::string dir = FreshDir("sweep_bad");
  for (const auto& [axes, message] : std::vector<std::pair<std::string, std::string>>{
           {R"({"pointer": "/zones/no_such_key", "values": [1]})",
            "/sweep/axes/0/pointer = \"/zones/no_such_key\": names no key"},
           {R"({"pointer": "/zones/ttc_threshold_s", "values": [4, 0]})",
            "/sweep/axes/0: point 1 (/zones/ttc_threshold_s = 0): /zones/ttc_threshold_s: must be > 0"},
           {R"({"pointer": "/perception/lidar/fov_deg", "values": []})", "/sweep/axes/0/values = []: must be a non-empty array"},
           {R"({"pointer": "/avoider/guidance/eta", "values": [-1]})", "/sweep/axes/0: point 0 (/avoider/guidance/eta = -1)"}}) {
    const std::string sweep = Sweep(dir, axes);
    const Result r = Saa("sweep " + sweep + " --journal " + dir + "/j --out " + dir + "/r.json");
    EXPECT_EQ(r.exit_code, 2) << axes << ": " << r.output;
    EXPECT_NE(r.output.find(sweep + ": " + message), std::string::npos) << r.output;
    EXPECT_FALSE(std::filesystem::exists(dir + "/r.json"));
    EXPECT_FALSE(std::filesystem::exists(dir + "/j"));
  }
}

// --estimate flies each point through saa estimate: each point's numbers are the estimate of the
// point's campaign alone.
TEST(SaaSweep, AnEstimateSweepGivesEachPointsEstimate) {
  const std::string dir = FreshDir("sweep_estimate");
  const std::string sweep = Sweep(dir);
  const std::string options = " --estimate mc --max-runs 48 --relative-error 0.5 --threads 2";
  Result r = Saa("sweep " + sweep + options + " --out " + dir + "/r.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json doc = Read(dir + "/r.json");
  EXPECT_EQ(doc["estimate"]["method"], "mc");
  r = saa::testing::Shell(std::string(SAA_BINARY) + " sweep " + sweep + " --point-config 3 > " + dir + "/p3.json");
  ASSERT_EQ(r.exit_code, 0);
  for (const char* avoider : {"none", "guidance"}) {
    r = Saa("estimate " + dir + "/p3.json --avoider " + avoider + " --method mc --max-runs 48 --relative-error 0.5 --out " + dir +
            "/e.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json e = Read(dir + "/e.json"), m = doc["points"][3]["metrics"][avoider];
    EXPECT_EQ(m["collision_rate"], e["p"]) << avoider;
    EXPECT_EQ(m["runs"], e["runs"]) << avoider;
    EXPECT_EQ(doc["points"][3]["estimates"][avoider]["ci95"], e["ci95"]) << avoider;
  }
  const json& m = doc["points"][3]["metrics"];
  if (m["none"]["collision_rate"].get<double>() > 0) {
    EXPECT_DOUBLE_EQ(m["guidance"]["risk_ratio"].get<double>(),
                     m["guidance"]["collision_rate"].get<double>() / m["none"]["collision_rate"].get<double>());
  }
  EXPECT_TRUE(m["guidance"]["unnecessary_intervention_rate"].is_null()) << "an estimate does not pair the pilot's runs";
  // Journals, shards and records are a campaign sweep's.
  r = Saa("sweep " + sweep + options + " --journal " + dir + "/j --out " + dir + "/r2.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/r2.json"));
}

TEST(SaaSweep, EveryShippedSweepValidates) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(SAA_SOURCE_DIR "/configs")) {
    if (entry.path().filename().string().rfind("sweep_", 0) != 0) continue;
    const Result r = Saa("validate " + entry.path().string());
    EXPECT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(": ok (sweep of "), std::string::npos) << r.output;
    ++n;
  }
  EXPECT_GE(n, 2);
}

#ifdef SAA_MPIEXEC
TEST(SaaSweep, TwoMpiRanksFlyTheSingleProcessSweep) {
  const std::string dir = FreshDir("sweep_mpi");
  const std::string sweep = Sweep(dir);
  Result r = Saa("sweep " + sweep + " --threads 2 --out " + dir + "/single.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = saa::testing::Shell(saa::testing::Mpirun(2) + SAA_BINARY " sweep " + sweep + " --threads 1 --journal " + dir +
                          "/mpi.journal --out " + dir + "/mpi.json 2>&1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("2 MPI rank(s)"), std::string::npos) << r.output;
  EXPECT_EQ(Comparable(Read(dir + "/mpi.json")), Comparable(Read(dir + "/single.json")));
  EXPECT_EQ(saa::testing::LineCount(dir + "/mpi.journal"), 1 + 12);
  // An estimate sweep: every rank runs the estimators, each batch spread over the ranks.
  const std::string estimate = " --estimate mc --max-runs 32 --relative-error 0.5";
  r = Saa("sweep " + sweep + estimate + " --threads 2 --out " + dir + "/single_estimate.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = saa::testing::Shell(saa::testing::Mpirun(2) + SAA_BINARY " sweep " + sweep + estimate + " --threads 1 --out " + dir +
                          "/mpi_estimate.json 2>&1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  json one = Read(dir + "/single_estimate.json"), two = Read(dir + "/mpi_estimate.json");
  for (json* d : {&one, &two}) {
    for (json& p : (*d)["points"]) {
      for (auto& [name, e] : p["estimates"].items()) {
        e.erase("threads"), e.erase("wall_time_s"), e.erase("simulated_s");
        if (e["aggregate"].is_object()) e["aggregate"].erase("solve_time_us");
      }
    }
  }
  EXPECT_EQ(Comparable(two), Comparable(one));
}
#endif

}  // namespace
