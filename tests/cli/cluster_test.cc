// Campaigns beyond one process, end to end through the saa binary: shards merged with saa
// merge, and (when saa is built with MPI) mpirun, each compared with a single-process run.

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "testing/mpi.h"
#include "testing/reports.h"
#include "testing/saa_cli.h"

namespace {

using saa::testing::Comparable;
using saa::testing::FreshDir;
using saa::testing::Result;
using saa::testing::Saa;
using saa::testing::Slurp;

// A small campaign, cheap enough to fly many times: 8-encounter blocks, 8 s encounters.
std::string SmallCampaign(const std::string& dir) {
  const std::string path = dir + "/campaign.json";
  std::ofstream(path) << R"({"campaign": {"encounters": 40, "block_size": 8, "avoiders": ["none", "guidance", "field"],
                              "distribution": {"duration_s": 8.0}},
                             "perception": {"mode": "ground_truth"}})";
  return path;
}

nlohmann::json Report(const std::string& path) { return Comparable(nlohmann::json::parse(Slurp(path))); }

TEST(SaaShards, ShardsRunAloneResumeAndMergeIntoTheSingleRunsReport) {
  const std::string dir = FreshDir("cli_shards");
  const std::string config = SmallCampaign(dir);
  Result r = Saa("campaign " + config + " --threads 2 --out " + dir + "/single.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Shard 1 of 3 stopped after one block, then resumed from its journal.
  r = Saa("campaign " + config + " --shard 1/3 --stop-after 8 --journal " + dir + "/s1.journal --out " + dir + "/s1.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("shard 1/3:interleaved: 2 of 5 blocks"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("partial: encounters [8, 16)"), std::string::npos) << r.output;
  EXPECT_EQ(Saa("merge " + dir + "/s1.json --out " + dir + "/none.json").exit_code, 2);
  r = Saa("campaign " + config + " --shard 1/3 --resume --journal " + dir + "/s1.journal --out " + dir + "/s1.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(shard 1/3:interleaved: encounters [8, 16), [32, 40))"), std::string::npos) << r.output;
  for (const char* i : {"0", "2"}) {
    r = Saa("campaign " + config + " --shard " + i + "/3 --out " + dir + "/s" + i + ".json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  // A missing part: exit 2, the gap listed, no report written.
  r = Saa("merge " + dir + "/s0.json " + dir + "/s2.json --out " + dir + "/merged.json");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("16 of the campaign's 40 encounters are in no part: [8, 16), [32, 40)"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/merged.json"));
  r = Saa("merge " + dir + "/s0.json " + dir + "/s2.json --allow-partial --out " + dir + "/partial.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("incomplete: 16 encounters missing"), std::string::npos) << r.output;
  EXPECT_FALSE(nlohmann::json::parse(Slurp(dir + "/partial.json"))["complete"]);
  r = Saa("merge " + dir + "/s2.json " + dir + "/s0.json " + dir + "/s1.json --out " + dir + "/merged.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(Report(dir + "/merged.json"), Report(dir + "/single.json"));
  // Two shards hold as many encounters, not the same ones: compare does not pair them.
  r = Saa("compare " + dir + "/s0.json " + dir + "/s1.json --avoider guidance");
  EXPECT_NE(r.output.find("unpaired"), std::string::npos) << r.output;
  r = Saa("compare " + dir + "/single.json " + dir + "/merged.json --avoider guidance");
  EXPECT_NE(r.output.find("paired, exact McNemar: 0 encounter(s)"), std::string::npos) << r.output;
  // The merged report gates as the single run's does.
  const std::string gate = " --avoider guidance --max-collision-rate 0.2";
  EXPECT_EQ(Saa("gate " + dir + "/merged.json" + gate).output, Saa("gate " + dir + "/single.json" + gate).output);
  // Bad shards and merges are bad input.
  for (const char* bad : {"3/3", "1/0", "x/2", "1/2:diagonal"}) {
    r = Saa("campaign " + config + " --shard " + bad + " --out " + dir + "/bad.json");
    EXPECT_EQ(r.exit_code, 2) << bad << ": " << r.output;
    EXPECT_NE(r.output.find("--shard"), std::string::npos) << r.output;
  }
  EXPECT_EQ(Saa("merge " + dir + "/s0.json " + dir + "/s0.json --out " + dir + "/bad.json").exit_code, 2);
  EXPECT_EQ(Saa("merge " + dir + "/s0.json --out " + dir + "/s0.json").exit_code, 2) << "the report would replace a part";
  EXPECT_FALSE(std::filesystem::exists(dir + "/bad.json"));
}

// Records without their wall-clock solve times, in file order.
std::vector<nlohmann::json> Records(const std::string& path) { return saa::testing::ComparableRecords(path); }

// The records of shards, merged, are the single run's records, line for line (solve times aside):
// interleaved shards found beside their reports, contiguous ones named in another order.
TEST(SaaShards, ShardRecordsMergeIntoTheSingleRunsRecordsInEncounterOrder) {
  const std::string dir = FreshDir("cli_shard_records");
  const std::string config = SmallCampaign(dir);
  Result r = Saa("campaign " + config + " --out " + dir + "/single.json --records " + dir + "/single.jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ASSERT_EQ(Records(dir + "/single.jsonl").size(), 120u) << "40 encounters, 3 avoiders";
  std::string interleaved, contiguous, contiguous_records;
  for (const char* i : {"0", "1", "2"}) {
    const std::string s = dir + "/i" + i, c = dir + "/c" + i;
    r = Saa("campaign " + config + " --shard " + i + "/3 --out " + s + ".json --records " + s + ".jsonl");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = Saa("campaign " + config + " --shard " + i + "/3:contiguous --out " + c + ".json --records " + c + ".rec");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    interleaved = s + ".json " + interleaved;  // 2, 1, 0: the order given does not matter
    contiguous = c + ".json " + contiguous, contiguous_records = c + ".rec " + contiguous_records;
  }
  // Interleaved shards' records, concatenated, are not in encounter order; merged, they are.
  EXPECT_EQ(Records(dir + "/i0.jsonl")[24]["encounter"], 24) << "shard 0 holds [0, 8) and [24, 32)";
  r = Saa("merge " + interleaved + "--out " + dir + "/mi.json --records " + dir + "/mi.jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("records: " + dir + "/mi.jsonl"), std::string::npos) << r.output;
  EXPECT_EQ(Records(dir + "/mi.jsonl"), Records(dir + "/single.jsonl"));
  EXPECT_EQ(Report(dir + "/mi.json"), Report(dir + "/single.json"));
  r = Saa("merge " + contiguous + "--out " + dir + "/mc.json --records " + dir + "/mc.jsonl --part-records " + contiguous_records);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(Records(dir + "/mc.jsonl"), Records(dir + "/single.jsonl"));
  // A part without its records beside it, records that are another part's, one line lost, a
  // line left over, or the records over a part: exit 2, naming the file, and nothing written.
  std::filesystem::remove(dir + "/mi.json"), std::filesystem::remove(dir + "/mi.jsonl");
  const std::string out = " --out " + dir + "/mi.json --records " + dir + "/mi.jsonl";
  r = Saa("merge " + contiguous + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("c2.jsonl: cannot open the records of " + dir + "/c2.json"), std::string::npos) << r.output;
  r = Saa("merge " + dir + "/c0.json " + dir + "/c1.json " + dir + "/c2.json" + out + " --part-records " + dir + "/c1.rec " +
          dir + "/c0.rec " + dir + "/c2.rec");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("c1.rec:1: the record of encounter 8 for none where " + dir + "/c0.json has encounter 0 for none next"),
            std::string::npos)
      << r.output;
  const std::string whole = Slurp(dir + "/i1.jsonl");
  std::ofstream(dir + "/i1.jsonl") << whole.substr(0, whole.rfind('\n', whole.size() - 2) + 1);
  r = Saa("merge " + interleaved + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("i1.jsonl:47: ends before the record of encounter 39 for field: not the records of"), std::string::npos)
      << r.output;
  std::ofstream(dir + "/i1.jsonl") << whole << whole.substr(0, whole.find('\n') + 1);
  r = Saa("merge " + interleaved + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("i1.jsonl:49: a line after the records of every encounter"), std::string::npos) << r.output;
  std::ofstream(dir + "/i1.jsonl") << whole.substr(0, 40) << "\n" << whole.substr(whole.find('\n') + 1);
  r = Saa("merge " + interleaved + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("i1.jsonl:1: not a record"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/mi.json"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/mi.jsonl"));
  r = Saa("merge " + dir + "/c0.json " + dir + "/c1.json " + dir + "/c2.json --out " + dir + "/mc.json --records " + dir +
          "/c0.rec --part-records " + contiguous_records);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("name the same file"), std::string::npos) << r.output;
}

// The cluster recipes of examples/cluster, run as they are without Slurm.
TEST(SaaRecipes, TheJobArrayRecipeRunLocallyGivesTheSingleRunsReportAndResumes) {
  const std::string dir = FreshDir("cli_recipe_array");
  const std::string config = SmallCampaign(dir);
  Result r = Saa("campaign " + config + " --out " + dir + "/single.json --records " + dir + "/single.jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string env = "SAA=" SAA_BINARY " SAA_PARTS_DIR=" + dir + "/parts SAA_OUT=" + dir + "/array.json SAA_RECORDS=" + dir +
                          "/array.jsonl ";
  const std::string recipe = env + "bash " SAA_SOURCE_DIR "/examples/cluster/run_array_locally.sh 3 " + config + " 2>&1";
  r = saa::testing::Shell(recipe);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(Report(dir + "/array.json"), Report(dir + "/single.json"));
  EXPECT_EQ(Records(dir + "/array.jsonl"), Records(dir + "/single.jsonl"));
  // Run again (a resubmitted array): every task resumes from its journal and flies nothing.
  r = saa::testing::Shell(recipe);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("16 encounters (16 from the journal)"), std::string::npos) << r.output;
  EXPECT_EQ(Report(dir + "/array.json"), Report(dir + "/single.json"));
  EXPECT_EQ(Records(dir + "/array.jsonl"), Records(dir + "/single.jsonl")) << "the journal's records, merged";
  // A lost task: the merge job fails, naming what is missing.
  std::filesystem::remove(dir + "/parts/part-1.json");
  r = saa::testing::Shell(env + "bash " SAA_SOURCE_DIR "/examples/cluster/merge.sbatch 2>&1");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("are in no part: [8, 16), [32, 40)"), std::string::npos) << r.output;
}

#ifdef SAA_MPIEXEC
using saa::testing::Mpirun;

Result Sh(const std::string& cmd) { return saa::testing::Shell(cmd + " 2>&1"); }

TEST(SaaMpi, TwoAndThreeRanksWriteTheSingleProcessReportRecordsAndJournal) {
  const std::string dir = FreshDir("cli_mpi");
  const std::string config = SmallCampaign(dir);
  Result r = Saa("campaign " + config + " --threads 2 --out " + dir + "/single.json --records " + dir + "/single.jsonl");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const auto& [ranks, threads] : {std::pair{2, 2}, std::pair{3, 1}}) {
    const std::string tag = dir + "/k" + std::to_string(ranks);
    r = Sh(Mpirun(ranks) + SAA_BINARY " campaign " + config + " --threads " + std::to_string(threads) + " --out " + tag +
            ".json --records " + tag + ".jsonl --journal " + tag + ".journal");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(std::to_string(ranks) + " MPI rank(s)"), std::string::npos) << r.output;
    EXPECT_EQ(Report(tag + ".json"), Report(dir + "/single.json")) << ranks << " ranks";
    EXPECT_EQ(Records(tag + ".jsonl"), Records(dir + "/single.jsonl")) << ranks << " ranks";
    // Rank 0 alone wrote: one report, one records file, one journal with every block once.
    EXPECT_EQ(saa::testing::LineCount(tag + ".journal"), 1 + 5);
    // The journal resumes under another rank count, and without MPI, flying nothing.
    r = Saa("campaign " + config + " --resume --journal " + tag + ".journal --out " + tag + "_resumed.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("40 encounters (40 from the journal)"), std::string::npos) << r.output;
    EXPECT_EQ(Report(tag + "_resumed.json"), Report(dir + "/single.json"));
  }
  // Only rank 0 wrote files: nothing else appeared in the directory.
  int files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1 + 2 + 2 * 4) << "campaign.json, the single run's two files, four per MPI run";
}

// The pid of the process whose environment says it is MPI rank `rank` of a job writing `marker`.
pid_t FindRank(int rank, const std::string& marker) {
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string env = Slurp(e.path() / "environ"), cmd = Slurp(e.path() / "cmdline");
    if (cmd.find(marker) != std::string::npos &&
        env.find(std::string("OMPI_COMM_WORLD_RANK=") + std::to_string(rank) + '\0') != std::string::npos) {
      return static_cast<pid_t>(std::stol(name));
    }
  }
  return -1;
}

TEST(SaaMpi, AKilledRankFailsTheJobAndTheJournalResumesUnderAnotherRankCount) {
  const std::string dir = FreshDir("cli_mpi_kill");
  // Long enough to be killed mid-flight: 24 blocks of 8 LIDAR encounters of 20 s.
  const std::string config = dir + "/long.json";
  std::ofstream(config) << R"({"campaign": {"encounters": 192, "block_size": 8, "avoiders": ["none", "guidance", "field"],
                                "distribution": {"duration_s": 20.0}}})";
  const std::string journal = dir + "/run.journal";
  const std::string job = Mpirun(3) + SAA_BINARY " campaign " + config + " --threads 1 --journal " + journal + " --out " + dir +
                          "/killed.json > " + dir + "/job.out 2>&1; echo $? > " + dir + "/job.rc";
  std::thread runner([&] { saa::testing::Shell(job); });
  ASSERT_TRUE(saa::testing::WaitForLines(journal, 3)) << "two blocks journaled";
  const pid_t victim = FindRank(1, journal);
  ASSERT_GT(victim, 0);
  ::kill(victim, SIGKILL);
  runner.join();
  const std::string rc = Slurp(dir + "/job.rc");
  EXPECT_NE(rc, "0\n") << "the job must fail: " << Slurp(dir + "/job.out");
  EXPECT_NE(Slurp(dir + "/job.out").find("exited on signal 9"), std::string::npos) << Slurp(dir + "/job.out");
  const int journaled = saa::testing::LineCount(journal) - 1;
  EXPECT_LT(journaled, 24) << "the kill came before the end";
  // Resumed under two ranks: the uninterrupted report.
  Result r = Sh(Mpirun(2) + SAA_BINARY " campaign " + config + " --threads 1 --resume --journal " + journal + " --out " + dir +
                 "/resumed.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(" + std::to_string(8 * journaled) + " from the journal)"), std::string::npos) << r.output;
  r = Saa("campaign " + config + " --out " + dir + "/single.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(Report(dir + "/resumed.json"), Report(dir + "/single.json"));
}

TEST(SaaRecipes, TheMpiRecipeGivesTheSingleRunsReport) {
  const std::string dir = FreshDir("cli_recipe_mpi");
  const std::string config = SmallCampaign(dir);
  Result r = Saa("campaign " + config + " --out " + dir + "/single.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = saa::testing::Shell(SAA_MPI_ENV "SAA=" SAA_BINARY
                          " SAA_RANKS=3 SAA_MPIRUN_ARGS=--oversubscribe SAA_OUT=" + dir + "/mpi.json bash " SAA_SOURCE_DIR
                          "/examples/cluster/mpi.sbatch " + config + " 2>&1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("3 MPI rank(s)"), std::string::npos) << r.output;
  EXPECT_EQ(Report(dir + "/mpi.json"), Report(dir + "/single.json"));
  EXPECT_EQ(saa::testing::LineCount(dir + "/mpi.journal"), 1 + 5);
}

// saa estimate under mpirun: every rank runs the estimator, each batch's runs are spread over
// them, and the estimate is the single process's (ce's and the mixture's stages, ams's small
// batches of moves).
TEST(SaaMpi, EstimatesAreTheSingleProcessEstimatesUnderThreeRanks) {
  const std::string dir = FreshDir("cli_mpi_estimate");
  const std::string model = SAA_SOURCE_DIR "/configs/campaign_nominal.json";
  for (const char* method : {"ce --ce-samples 40", "ams --particles 20 --kill 2 --moves 1", "mixture --mixture-samples 40"}) {
    const std::string common = std::string(" estimate ") + model + " --avoider guidance --method " + method +
                               " --max-runs 120 --seed 11 --threads 1 --perception ground_truth";
    Result r = Saa(common + " --out " + dir + "/single.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = Sh(Mpirun(3) + SAA_BINARY + common + " --out " + dir + "/mpi.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find("3 MPI rank(s)"), std::string::npos) << r.output;
    nlohmann::json one = nlohmann::json::parse(Slurp(dir + "/single.json")), three = nlohmann::json::parse(Slurp(dir + "/mpi.json"));
    for (nlohmann::json* j : {&one, &three}) {
      j->erase("threads"), j->erase("wall_time_s");
      if ((*j)["aggregate"].is_object()) (*j)["aggregate"].erase("solve_time_us");  // wall-clock measurements
    }
    // Compared field by field: a whole report in a failure message is unreadable.
    for (const auto& [key, value] : one.items()) EXPECT_EQ(value, three[key]) << method << ": /" << key;
    EXPECT_EQ(one.size(), three.size());
  }
}

TEST(SaaMpi, AnEstimateJournalResumesUnderAnotherRankCountToTheSingleProcessEstimate) {
  const std::string dir = FreshDir("cli_mpi_estimate_journal");
  const std::string common =
      std::string(" estimate ") + SAA_SOURCE_DIR "/configs/campaign_nominal.json" +
      " --avoider guidance --method ams --particles 10 --kill 1 --moves 1 --max-runs 60 --seed 11 --threads 1"
      " --perception ground_truth";
  Result r = Saa(common + " --out " + dir + "/single.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string journal = dir + "/e.journal";
  r = Sh(Mpirun(3) + SAA_BINARY + common + " --journal " + journal + " --out " + dir + "/three.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Rank 0 alone wrote the journal: its header and one line per batch. Keep two batches.
  const std::vector<std::string> lines = saa::testing::Lines(journal);
  ASSERT_GE(lines.size(), 4u);
  std::uint64_t kept_runs = 0;
  {
    std::ofstream cut(journal, std::ios::trunc);
    for (std::size_t i = 0; i < 3; ++i) {
      cut << lines[i] << "\n";
      if (i > 0) kept_runs += nlohmann::json::parse(lines[i])["runs"].size();
    }
  }
  r = Sh(Mpirun(2) + SAA_BINARY + common + " --journal " + journal + " --resume --out " + dir + "/resumed.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("(" + std::to_string(kept_runs) + " from the journal)"), std::string::npos) << r.output;
  nlohmann::json one = nlohmann::json::parse(Slurp(dir + "/single.json"));
  for (const std::string name : {"three.json", "resumed.json"}) {
    nlohmann::json other = nlohmann::json::parse(Slurp(dir + "/" + name));
    for (nlohmann::json* j : {&one, &other}) {
      j->erase("threads"), j->erase("wall_time_s");
      if ((*j)["aggregate"].is_object()) (*j)["aggregate"].erase("solve_time_us");  // wall-clock measurements
    }
    for (const auto& [key, value] : one.items()) EXPECT_EQ(value, other[key]) << name << ": /" << key;
  }
  EXPECT_EQ(saa::testing::Lines(journal).size(), lines.size()) << "every batch journaled once";
}

TEST(SaaMpi, RanksThatDisagreeAndOtherCommandsAreRefused) {
  const std::string dir = FreshDir("cli_mpi_refused");
  const std::string config = SmallCampaign(dir);
  // MPMD: rank 1 flies another seed. Rank 0 refuses it before any work; nothing is written.
  Result r = Sh(SAA_MPI_ENV SAA_MPIEXEC " --oversubscribe -n 1 " SAA_BINARY
                 " campaign " + config + " --out " + dir + "/r.json : -n 1 " SAA_BINARY " campaign " + config +
                 " --seed 9 --out " + dir + "/r.json");
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("MPI rank 1 flies another campaign"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/r.json"));
  r = Sh(Mpirun(2) + SAA_BINARY " replay");
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("only saa campaign, saa sweep and saa estimate run under mpirun"), std::string::npos) << r.output;
  // A rank-0-only failure (its report cannot be written) ends the job, never hangs it.
  r = Sh(Mpirun(2) + SAA_BINARY " campaign " + config + " --out " + dir + "/no/such/dir/r.json");
  EXPECT_EQ(r.exit_code, 3) << r.output;  // as without MPI: an output that cannot be written
}
#endif

}  // namespace
