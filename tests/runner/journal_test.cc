#include "runner/journal.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <sstream>

#include "engine/json_input.h"
#include "reports/campaign.h"
#include "runner/versions.h"
#include "testing/files.h"
#include "testing/reports.h"

// Journals as campaigns use them: written by real (stopped) runs, resumed by reports::RunCampaign.
namespace saa::reports {
namespace {

using runner::JournalHeader;

sampler::CampaignConfig Small(std::uint64_t encounters = 12) {
  sampler::CampaignConfig c;
  c.encounters = encounters;
  c.avoiders = {"none", "field"};
  c.block_size = 4;
  c.distribution.duration_s = 6.0;
  c.base.perception.mode = engine::PerceptionMode::kGroundTruth;
  return c;
}

using saa::testing::Comparable;
nlohmann::json Comparable(const sampler::CampaignConfig& c, const CampaignResult& r) {
  return Comparable(nlohmann::json::parse(CampaignReportJson(c, r).dump()));
}
using saa::testing::Slurp;

std::vector<std::string> Lines(const std::string& path) {
  std::vector<std::string> out;
  std::istringstream in(Slurp(path));
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

void WriteLines(const std::string& path, const std::vector<std::string>& lines, const std::string& tail = "") {
  std::ofstream out(path, std::ios::trunc);
  for (const std::string& l : lines) out << l << '\n';
  out << tail;
}

// A journal of the first `blocks` blocks of `c`, made by a real (stopped) run.
std::string MakeJournal(const sampler::CampaignConfig& c, const std::string& name, std::uint64_t blocks) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::remove(path.c_str());
  RunOptions o;
  o.journal = path;
  o.stop_after = blocks * static_cast<std::uint64_t>(c.block_size);
  RunCampaign(c, o);
  return path;
}

std::string ErrorResuming(const sampler::CampaignConfig& c, const std::string& path) {
  RunOptions o;
  o.journal = path;
  o.resume = true;
  try {
    RunCampaign(c, o);
  } catch (const engine::InputError& e) {
    return e.what();
  }
  return "resumed";
}

// Resumes `c` from the journal at `path`; the warnings it gave.
std::vector<std::string> ResumeWarnings(const sampler::CampaignConfig& c, const std::string& path, CampaignResult* result) {
  RunOptions o;
  o.journal = path;
  o.resume = true;
  std::vector<std::string> warnings;
  o.warn = [&](const std::string& w) { warnings.push_back(w); };
  *result = RunCampaign(c, o);
  return warnings;
}

TEST(Journal, ATornLastLineIsDroppedWithAWarningAndTheResultIsExact) {
  const sampler::CampaignConfig c = Small();
  const CampaignResult whole = RunCampaign(c, {});
  const std::string path = MakeJournal(c, "torn.journal", 2);
  std::vector<std::string> lines = Lines(path);
  ASSERT_EQ(lines.size(), 3u);
  // The kill cut the last block's line: half of it, no newline.
  const std::string torn = lines[2].substr(0, lines[2].size() / 2);
  lines.pop_back();
  WriteLines(path, lines, torn);
  CampaignResult resumed;
  const std::vector<std::string> warnings = ResumeWarnings(c, path, &resumed);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0], path + ": line 3: dropped a torn last line (" + std::to_string(torn.size()) +
                             " bytes, cut by an interruption); its block runs again");
  EXPECT_EQ(resumed.resumed_encounters, 4u);
  EXPECT_EQ(Comparable(c, resumed), Comparable(c, whole));
  const std::vector<std::string> after = Lines(path);
  ASSERT_EQ(after.size(), 4u) << "header and three whole blocks";
  for (const std::string& l : after) EXPECT_FALSE(nlohmann::json::parse(l, nullptr, false).is_discarded()) << l;
}

TEST(Journal, DamageBeforeTheLastLineIsAnErrorAndTheJournalIsKept) {
  const sampler::CampaignConfig c = Small();
  const std::string path = MakeJournal(c, "damaged.journal", 2);
  std::vector<std::string> lines = Lines(path);
  lines[1] = "garbage";
  WriteLines(path, lines);
  const std::string before = Slurp(path);
  const std::string e = ErrorResuming(c, path);
  EXPECT_EQ(e.rfind(path + ": line 2: invalid JSON", 0), 0u) << e;
  EXPECT_NE(e.find("only a last line may be torn"), std::string::npos) << e;
  EXPECT_EQ(Slurp(path), before) << "a refused journal must not be touched";

  // A record of the wrong encounter in an otherwise well-formed line.
  lines = Lines(MakeJournal(c, "damaged.journal", 2));
  nlohmann::json block = nlohmann::json::parse(lines[2]);
  block["records"][2]["encounter"] = 7;
  lines[2] = block.dump();
  WriteLines(path, lines);
  EXPECT_EQ(ErrorResuming(c, path), path + ": line 3: /records/2: encounter 7 of none where block 1 has encounter 5 of none");
}

TEST(Journal, AForeignFileOrAnotherCampaignsJournalIsRefusedWithTheReason) {
  const sampler::CampaignConfig c = Small();
  const std::string path = ::testing::TempDir() + "/foreign.journal";
  WriteLines(path, {"this is not json", "{}"});
  EXPECT_EQ(ErrorResuming(c, path), path + ": not a saa campaign journal (its first line is not JSON)");
  WriteLines(path, {R"({"report": 1})"});
  EXPECT_EQ(ErrorResuming(c, path), path + ": not a saa campaign journal (its first line is not a saa.campaign header)");
  MakeJournal(c, "foreign.journal", 1);
  sampler::CampaignConfig other = c;
  other.seed = 99;
  EXPECT_NE(ErrorResuming(other, path).find("journal of another campaign: campaign_hash"), std::string::npos);
  other = c;
  other.first = 4;
  EXPECT_EQ(ErrorResuming(other, path), path + ": journal starts at encounter 0, this campaign at 4");
}

TEST(Journal, AHeaderWithFieldsOfTheWrongTypeIsRefusedNotAnException) {
  // Found by fuzz_journal: a header whose "journal" field is a number made the reader throw a
  // json type_error (exit 1, a raw parser message) instead of refusing the file.
  const sampler::CampaignConfig c = Small();
  const std::string path = ::testing::TempDir() + "/wrong_types.journal";
  WriteLines(path, {R"({"journAal":"saa.campaign","journal":1,"campaign_hash":"659be3dd7f6190b3","first":0,"block_size":2})"});
  EXPECT_EQ(ErrorResuming(c, path), path + ": not a saa campaign journal (its first line is not a saa.campaign header)");
  WriteLines(path, {R"({"journal":"saa.campaign","version":"one"})"});
  EXPECT_EQ(ErrorResuming(c, path), path + ": journal version \"one\"; this saa reads version 1");
  WriteLines(path, {nlohmann::json::parse(JournalHeader(c)).dump(), R"({"block":"zero","records":[]})"});
  EXPECT_EQ(ErrorResuming(c, path),
            path + ": line 2: not a journal block (an object with an unsigned \"block\" and \"records\")");
}

TEST(Journal, ATornHeaderStartsAfreshButAnUnterminatedForeignLineIsRefused) {
  const sampler::CampaignConfig c = Small(4);
  const std::string path = ::testing::TempDir() + "/torn_header.journal";
  const std::string header = JournalHeader(c);
  WriteLines(path, {}, header.substr(0, header.size() / 2));  // killed while writing the header
  CampaignResult r;
  const std::vector<std::string> warnings = ResumeWarnings(c, path, &r);
  EXPECT_EQ(r.encounters_done, 4u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("only a torn header"), std::string::npos) << warnings[0];
  EXPECT_EQ(Lines(path).size(), 2u);
  WriteLines(path, {}, "my notes, no newline");
  EXPECT_EQ(ErrorResuming(c, path), path + ": not a saa campaign journal (one unterminated line that is not a journal header)");
  EXPECT_EQ(Slurp(path), "my notes, no newline");
}

TEST(Journal, AnExistingJournalIsNeverOverwrittenWithoutResume) {
  const sampler::CampaignConfig c = Small();
  const std::string path = MakeJournal(c, "kept.journal", 1);
  const std::string before = Slurp(path);
  RunOptions o;
  o.journal = path;
  try {
    RunCampaign(c, o);
    FAIL() << "overwrote a journal";
  } catch (const engine::InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": a journal is already there (" + std::to_string(before.size()) +
                                         " bytes): add --resume to continue it, or remove it to start over");
  }
  EXPECT_EQ(Slurp(path), before);
}

TEST(Journal, ResumingWithAnotherCountKeepsBlocksBeyondTheRangeAndRerunsShortOnes) {
  // 12 encounters in blocks of 4; resume as 6 encounters (block 1 is then 2 long), then as 12.
  const sampler::CampaignConfig c = Small(12);
  const CampaignResult whole = RunCampaign(c, {});
  const std::string path = MakeJournal(c, "count.journal", 3);
  sampler::CampaignConfig shorter = c;
  shorter.encounters = 6;
  RunOptions o;
  o.journal = path;
  o.resume = true;
  const CampaignResult six = RunCampaign(shorter, o);
  EXPECT_EQ(six.encounters_done, 6u);
  EXPECT_EQ(six.resumed_encounters, 4u) << "block 0 from the journal; block 1 is shorter now and runs again";
  EXPECT_EQ(Comparable(shorter, six), Comparable(shorter, RunCampaign(shorter, {})));
  const CampaignResult twelve = RunCampaign(c, o);
  EXPECT_EQ(twelve.resumed_encounters, 12u) << "every full block was kept, though the shorter run did not use them";
  EXPECT_EQ(Comparable(c, twelve), Comparable(c, whole));
}

TEST(Journal, ResumingWithoutAJournalStartsAfreshWithAWarning) {
  const sampler::CampaignConfig c = Small(4);
  const std::string path = ::testing::TempDir() + "/absent.journal";
  std::remove(path.c_str());
  CampaignResult r;
  const std::vector<std::string> warnings = ResumeWarnings(c, path, &r);
  EXPECT_EQ(r.encounters_done, 4u);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_EQ(warnings[0], path + ": no journal yet: starting the campaign from the beginning");
  EXPECT_EQ(Lines(path).size(), 2u);
}

// The journal's header line, as another build of saa would have written it.
void RewriteBuild(const std::string& path, const nlohmann::json& build) {
  std::vector<std::string> lines = Lines(path);
  nlohmann::ordered_json header = nlohmann::ordered_json::parse(lines.at(0));
  header.erase("tool_version"), header.erase("tool_commit");
  for (const auto& [key, value] : build.items()) header[key] = value;
  lines[0] = header.dump();
  WriteLines(path, lines);
}

TEST(Journal, AnotherBuildsJournalIsRefusedNamingBothUnlessAllowedAndThenEveryBuildIsNamed) {
  const sampler::CampaignConfig c = Small();
  const CampaignResult whole = RunCampaign(c, {});
  const std::string mine = "saa " + runner::ToolVersion() + " (commit " + runner::ToolCommit() + ")";
  const std::string path = MakeJournal(c, "other_build.journal", 1);
  EXPECT_EQ(nlohmann::json::parse(Lines(path).at(0))["tool_commit"], runner::ToolCommit()) << "the header names its build";
  RewriteBuild(path, {{"tool_version", runner::ToolVersion()}, {"tool_commit", "0123456789ab"}});
  const std::string refused = ErrorResuming(c, path);
  EXPECT_EQ(refused, path + ": the journal holds results of saa " + runner::ToolVersion() +
                         " (commit 0123456789ab), and this is " + mine +
                         ": resuming would mix two builds' results in one campaign; resume with that build, or add "
                         "--allow-other-build to accept the mix (the report then names every build)");
  EXPECT_EQ(Lines(path).size(), 2u) << "a refused journal is left as it was";

  RunOptions o;
  o.journal = path, o.resume = true, o.allow_other_build = true;
  const CampaignResult mixed = RunCampaign(c, o);
  EXPECT_EQ(mixed.resumed_encounters, 4u);
  ASSERT_EQ(mixed.builds.size(), 2u);
  EXPECT_EQ(mixed.builds[0].tool_commit, "0123456789ab");
  EXPECT_EQ(mixed.builds[1], runner::ThisBuild());
  nlohmann::json report = Comparable(c, mixed);
  ASSERT_TRUE(report.contains("builds"));
  EXPECT_EQ(report["builds"][0]["tool_commit"], "0123456789ab");
  report.erase("builds");
  EXPECT_EQ(report, Comparable(c, whole)) << "the same results, with every build named";
  // The journal records the build that resumed it, before that build's blocks.
  const std::vector<std::string> lines = Lines(path);
  ASSERT_EQ(lines.size(), 5u) << "header, block 0, resumed_by, blocks 1 and 2";
  EXPECT_EQ(nlohmann::json::parse(lines[2]), nlohmann::json({{"resumed_by", runner::BuildJson(runner::ThisBuild())}}));

  // Resumed again by this build: nothing more to record, and still both builds.
  const CampaignResult again = RunCampaign(c, o);
  EXPECT_EQ(again.builds, mixed.builds);
  EXPECT_EQ(Lines(path).size(), 5u);
  // The header alone says the other build: without the flag it is refused still.
  EXPECT_NE(ErrorResuming(c, path).find("holds results of saa " + runner::ToolVersion() + " (commit 0123456789ab)"),
            std::string::npos);
}

// Begun by this build, resumed by another, resumed by this one again: both builds named, the
// other first, and this build's return recorded, since the last lines were the other's.
TEST(Journal, ABuildThatReturnsIsRecordedAgainAndNamedLast) {
  const sampler::CampaignConfig c = Small();
  const std::string path = MakeJournal(c, "returning_build.journal", 1);
  const nlohmann::json other = {{"tool_version", runner::ToolVersion()}, {"tool_commit", "0123456789ab"}};
  std::vector<std::string> lines = Lines(path);
  lines.push_back(nlohmann::json({{"resumed_by", other}}).dump());
  WriteLines(path, lines);
  RunOptions o;
  o.journal = path, o.resume = true, o.allow_other_build = true;
  const CampaignResult r = RunCampaign(c, o);
  ASSERT_EQ(r.builds.size(), 2u);
  EXPECT_EQ(r.builds[0].tool_commit, "0123456789ab");
  EXPECT_EQ(r.builds[1], runner::ThisBuild());
  lines = Lines(path);
  ASSERT_EQ(lines.size(), 6u) << "header, block 0, the other build, this one again, blocks 1 and 2";
  EXPECT_EQ(nlohmann::json::parse(lines[3]), nlohmann::json({{"resumed_by", runner::BuildJson(runner::ThisBuild())}}));
}

TEST(Journal, AJournalThatNamesNoBuildIsAnotherBuilds) {
  const sampler::CampaignConfig c = Small(4);
  const std::string path = MakeJournal(c, "no_build.journal", 1);
  RewriteBuild(path, nlohmann::json::object());  // as journals were before they named their build
  EXPECT_NE(ErrorResuming(c, path).find(": the journal holds results of a saa that did not record its build, and this is saa"),
            std::string::npos);
  RewriteBuild(path, {{"tool_version", 1}, {"tool_commit", "x"}});
  EXPECT_EQ(ErrorResuming(c, path), path + ": line 1: tool_version and tool_commit must both be non-empty strings");
}

TEST(Journal, AnEstimateJournalOfAnotherBuildIsRefusedUnlessAllowed) {
  const std::string path = ::testing::TempDir() + "/estimate_other_build.journal";
  std::remove(path.c_str());
  nlohmann::ordered_json header = {{"journal", "saa.estimate"}, {"version", 1}, {"avoider", "none"}};
  const nlohmann::ordered_json build = runner::BuildJson(runner::ThisBuild());  // outlives the loop
  for (const auto& [key, value] : build.items()) header[key] = value;
  const auto any_run = [](const std::string&, std::uint64_t) {};
  { runner::EstimateJournal(path, header, false, any_run).Append(0, {"run 0", "run 1"}); }
  RewriteBuild(path, {{"tool_version", runner::ToolVersion()}, {"tool_commit", "fedcba987654"}});
  try {
    runner::EstimateJournal journal(path, header, true, any_run);
    FAIL() << "resumed another build's estimate";
  } catch (const engine::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("(commit fedcba987654), and this is saa"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("in one estimate; resume with that build"), std::string::npos) << e.what();
  }
  const runner::EstimateJournal journal(path, header, true, any_run, /*allow_other_build=*/true);
  EXPECT_EQ(journal.journaled_runs(), 2u) << "the other build's batch is read";
  ASSERT_EQ(journal.mixed_builds().size(), 2u);
  EXPECT_EQ(journal.mixed_builds()[0].tool_commit, "fedcba987654");
}

}  // namespace
}  // namespace saa::reports
