// Campaigns beyond one process, end to end through the saa binary: shards merged with saa
// merge, and (when saa is built with MPI) mpirun, each compared with a single-process run.

#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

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

}  // namespace
