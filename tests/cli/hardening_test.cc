// The saa binary against hostile inputs, failing disks and signals: exit codes, messages, and
// what the output targets are afterwards. Devices are made in a temporary directory, never
// the system's own /dev.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "testing/reports.h"
#include "testing/saa_cli.h"

namespace {

namespace fs = std::filesystem;
using saa::testing::Background;
using saa::testing::Entries;
using saa::testing::Result;
using saa::testing::Saa;
using saa::testing::Slurp;
using saa::testing::WaitForLines;
using saa::testing::WriteTemp;

// A tiny campaign: ground truth, short flights.
const std::string kTiny = "campaign --encounters 3 --avoiders none --perception ground_truth --threads 1";

std::string Dir(const std::string& name) { return saa::testing::FreshDir("hardening_" + name); }

bool IsCharDevice(const std::string& path) {
  struct stat st {};
  return ::lstat(path.c_str(), &st) == 0 && S_ISCHR(st.st_mode);
}

bool MakeDevice(const std::string& path, unsigned minor) { return ::mknod(path.c_str(), S_IFCHR | 0666, makedev(1, minor)) == 0; }

using saa::testing::Comparable;

TEST(SaaHardening, ADeviceTargetIsWrittenInPlaceAndAFullOneFailsTheRun) {
  const std::string dir = Dir("devices");
  if (!MakeDevice(dir + "/full", 7) || !MakeDevice(dir + "/null", 3)) GTEST_SKIP() << "mknod needs CAP_MKNOD";
  const Result full = Saa(kTiny + " --out " + dir + "/full");
  EXPECT_EQ(full.exit_code, 3) << full.output;
  EXPECT_NE(full.output.find("saa: error: " + dir + "/full: write failed: No space left on device"), std::string::npos)
      << full.output;
  const Result null = Saa(kTiny + " --out " + dir + "/null --records " + dir + "/null");
  EXPECT_EQ(null.exit_code, 0) << null.output;
  EXPECT_TRUE(IsCharDevice(dir + "/full"));
  EXPECT_TRUE(IsCharDevice(dir + "/null"));
  EXPECT_EQ(Entries(dir), 2) << "no temporary or replacement file beside the devices";
  // Records to a full device: the run fails, and says so.
  const Result records = Saa(kTiny + " --out " + dir + "/r.json --records " + dir + "/full");
  EXPECT_EQ(records.exit_code, 3) << records.output;
  EXPECT_NE(records.output.find(dir + "/full: write failed: No space left on device"), std::string::npos) << records.output;
}

TEST(SaaHardening, AFifoTargetReceivesTheReportAndStaysAFifo) {
  const std::string dir = Dir("fifo"), fifo = dir + "/report.pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::string got;
  std::thread reader([&] { got = Slurp(fifo); });
  const Result r = Saa(kTiny + " --out " + fifo);
  reader.join();
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json report = nlohmann::json::parse(got);
  EXPECT_EQ(report["schema"], "saa.report");
  EXPECT_EQ(report["encounters"], 3);
  struct stat st {};
  ASSERT_EQ(::lstat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
}

TEST(SaaHardening, ASymlinkedReportIsWrittenThroughTheLink) {
  const std::string dir = Dir("symlink");
  fs::create_symlink("real.json", dir + "/link.json");
  const Result r = Saa(kTiny + " --out " + dir + "/link.json");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::is_symlink(dir + "/link.json"));
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir + "/real.json"))["schema"], "saa.report");
  EXPECT_EQ(Entries(dir), 2);
}

TEST(SaaHardening, AnUnwritableReportFailsBeforeAnyWork) {
  const Result r = Saa(kTiny + " --out /nonexistent-dir/report.json");
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("saa: error: /nonexistent-dir/report.json: cannot create a file in /nonexistent-dir"),
            std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("encounters"), std::string::npos) << "the campaign ran before the error";
}

TEST(SaaHardening, AFailedWriteToStdoutIsAnError) {
  const std::string dir = Dir("stdout");
  if (MakeDevice(dir + "/full", 7)) {
    for (const std::string args :
         {"defaults", "sample --encounter 3", "validate " SAA_SOURCE_DIR "/configs/paper_two_objects.json"}) {
      const Result r = saa::testing::Shell(std::string(SAA_BINARY) + " " + args + " 2>" + dir + "/err >" + dir + "/full");
      EXPECT_EQ(r.exit_code, 3) << args;
      EXPECT_EQ(Slurp(dir + "/err"), "saa: error: stdout: write failed: No space left on device\n") << args;
    }
  }
  // A pipe whose reader has gone: EPIPE, not a silent death by SIGPIPE.
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::close(fds[0]);
  Background b({"defaults"}, "epipe", fds[1]);
  ::close(fds[1]);
  EXPECT_EQ(b.Wait(), 3);
  EXPECT_EQ(b.err(), "saa: error: stdout: write failed: Broken pipe\n");
}

TEST(SaaHardening, HostileJsonIsAClearBadInput) {
  const struct {
    std::string json, expected;
  } cases[] = {
      {std::string(100000, '[') + std::string(100000, ']'), ": nested deeper than 64 levels"},
      {R"({"scenario": {"duration_s": 1e400}})",
       ": /scenario/duration_s = 1e400: number out of range (a double holds magnitudes up to 1.8e308)"},
      {R"({"sim": {"dt_s": 0.001, "dt_s": 0.002}})", ": /sim/dt_s: duplicate key (each key may appear once in an object)"},
      {"\xEF\xBB\xBF{}", ": starts with a UTF-8 byte-order mark"},
      {"{\"description\": \"" + std::string(17 << 20, 'x') + "\"}", ": larger than the 16 MiB limit for a config"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string path = WriteTemp("hostile" + std::to_string(i++) + ".json", c.json);
    for (const std::string verb : {"validate ", "replay ", "campaign "}) {
      const Result r = Saa(verb + path);
      EXPECT_EQ(r.exit_code, 2) << verb << c.expected << "\n" << r.output.substr(0, 300);
      EXPECT_EQ(r.output.rfind("saa: error: " + path + ": ", 0), 0u) << r.output.substr(0, 300);
      EXPECT_NE(r.output.find(c.expected), std::string::npos) << r.output.substr(0, 300);
      EXPECT_LT(r.output.size(), 400u) << "the message must not echo the input";
    }
  }
}

TEST(SaaHardening, QuantitiesThatDriveCostHaveLimitsNamedInTheMessage) {
  const std::string objects = [] {
    nlohmann::json j;
    j["scenario"]["objects"] = nlohmann::json::array();
    for (int i = 0; i < 200000; ++i) j["scenario"]["objects"].push_back({{"radius_m", 1}});
    return j.dump();
  }();
  const struct {
    std::string json, expected;
  } cases[] = {
      {R"({"sim": {"dt_s": 1e-12}})", "/sim/dt_s = 1e-12: must be in [1e-05, 0.1)"},
      {R"({"scenario": {"duration_s": 1e9}})", "/scenario/duration_s = 1000000000.0: must be in (0, 3600]"},
      {objects, "/scenario/objects: holds 200000 objects; at most 256 are allowed"},
      {R"({"perception": {"lidar": {"resolution_deg": 1e-6}}})",
       "/perception/lidar/resolution_deg = 1e-06: must be in [0.01, 10)"},
      {R"({"campaign": {"encounters": 5000000000}})", "/campaign/encounters = 5000000000: must be in [1, 1000000000]"},
      {R"({"campaign": {"block_size": 1000000}})", "/campaign/block_size = 1000000: must be in [1, 65536]"},
      {R"({"campaign": {"distribution": {"duration_s": 1e6}}})",
       "/campaign/distribution/duration_s = 1000000.0: must be in (0, 3600]"},
      {R"({"avoider": {"mpc": {"max_iterations": 1000000}}})", "/avoider/mpc/max_iterations = 1000000: must be in [1, 10000]"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const std::string path = WriteTemp("costly" + std::to_string(i++) + ".json", c.json);
    const Result r = Saa("validate " + path);
    EXPECT_EQ(r.exit_code, 2) << c.expected << "\n" << r.output.substr(0, 300);
    EXPECT_NE(r.output.find(path + ": " + c.expected), std::string::npos) << r.output.substr(0, 300);
    EXPECT_LT(r.output.size(), 400u);
  }
  const Result big = Saa("campaign --encounters 2000000000");
  EXPECT_EQ(big.exit_code, 2) << big.output;
  EXPECT_NE(big.output.find("--encounters 2000000000: must be <= 1000000000"), std::string::npos) << big.output;
  // Within the limits, validate says what a run will cost.
  const Result ok = Saa("validate " SAA_SOURCE_DIR "/configs/campaign_default.json");
  EXPECT_EQ(ok.exit_code, 0) << ok.output;
  EXPECT_NE(ok.output.find("cost: 1000 encounter(s) x 5 avoider(s) x 30000 steps of 1 ms, 1200 LIDAR scans of 1081 beams each; "
                           "roughly 42.9 core-s"),
            std::string::npos)
      << ok.output;
}

TEST(SaaHardening, DamagedReportsAndJournalsAreBadInputs) {
  const std::string dir = Dir("damaged");
  const std::string report = dir + "/report.json";
  ASSERT_EQ(Saa(kTiny + " --out " + report).exit_code, 0);
  nlohmann::json j = nlohmann::json::parse(Slurp(report));
  j["avoiders"]["none"]["collisions"] = "many";
  const std::string bad = WriteTemp("bad_report.json", j.dump());
  const Result g = Saa("gate " + bad + " --avoider none --max-collision-rate 0.5");
  EXPECT_EQ(g.exit_code, 2) << g.output;
  EXPECT_NE(g.output.find(bad + ": /avoiders/none/collisions: must be an integer >= 0, not \"many\""), std::string::npos)
      << g.output;
  j = nlohmann::json::parse(Slurp(report));
  j["avoiders"]["none"]["collided_encounters"] = {1};
  const std::string inconsistent = WriteTemp("inconsistent_report.json", j.dump());
  const Result c = Saa("compare " + inconsistent + " " + report + " --avoider none");
  EXPECT_EQ(c.exit_code, 2) << c.output;
  EXPECT_NE(c.output.find("/avoiders/none/collided_encounters: lists 1 encounters for 3 collisions"), std::string::npos)
      << c.output;

  // A journal holding garbage is refused, and kept as it was.
  const std::string journal = WriteTemp("garbage.journal", "not a journal\n");
  const Result resume = Saa(kTiny + " --out " + dir + "/r.json --journal " + journal + " --resume");
  EXPECT_EQ(resume.exit_code, 2) << resume.output;
  EXPECT_NE(resume.output.find("saa: error: " + journal + ": not a saa campaign journal"), std::string::npos) << resume.output;
  EXPECT_EQ(Slurp(journal), "not a journal\n");
  // Without --resume an existing journal is never overwritten.
  const Result fresh = Saa(kTiny + " --out " + dir + "/r.json --journal " + journal);
  EXPECT_EQ(fresh.exit_code, 2) << fresh.output;
  EXPECT_NE(fresh.output.find("a journal is already there (14 bytes): add --resume to continue it, or remove it to start over"),
            std::string::npos)
      << fresh.output;
  EXPECT_EQ(Slurp(journal), "not a journal\n");
  // A journal must be a regular file; two outputs must not name one file.
  const std::string fifo = dir + "/journal.pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const Result on_fifo = Saa(kTiny + " --out " + dir + "/r.json --journal " + fifo);
  EXPECT_EQ(on_fifo.exit_code, 2) << on_fifo.output;
  EXPECT_NE(on_fifo.output.find("saa: error: " + fifo + ": a journal must be a regular file"), std::string::npos)
      << on_fifo.output;
  const Result same = Saa(kTiny + " --out " + dir + "/j.journal --journal " + dir + "/./j.journal");
  EXPECT_EQ(same.exit_code, 2) << same.output;
  EXPECT_NE(same.output.find("saa: error: --out and --journal name the same file, " + dir + "/j.journal: give each its own"),
            std::string::npos)
      << same.output;
  EXPECT_FALSE(fs::exists(dir + "/j.journal"));
}

// A campaign of blocks long enough to interrupt: one thread, LIDAR, two avoiders. About 0.35 s
// in all on the development VM; the signal comes after two blocks of ten.
const char* kSignalCampaign = R"({"campaign": {"encounters": 40, "block_size": 4, "avoiders": ["none", "guidance"],
    "distribution": {"duration_s": 20}}})";

void InterruptAndResume(int sig, int expected_exit, const std::string& name) {
  const std::string dir = Dir(name);
  const std::string config = WriteTemp(name + ".json", kSignalCampaign);
  const std::string journal = dir + "/j.journal", report = dir + "/report.json", records = dir + "/records.jsonl";
  Background run({"campaign", config, "--threads", "1", "--journal", journal, "--out", report, "--records", records}, name);
  ASSERT_TRUE(WaitForLines(journal, 3)) << "the campaign never journaled two blocks";
  run.Signal(sig);
  const int code = run.Wait();
  ASSERT_EQ(code, expected_exit) << run.out() << run.err();
  EXPECT_NE(run.err().find(sig == SIGINT ? "saa: interrupted by SIGINT" : "saa: interrupted by SIGTERM"), std::string::npos)
      << run.err();
  const nlohmann::json partial = nlohmann::json::parse(Slurp(report));
  EXPECT_EQ(partial["complete"], false);
  EXPECT_EQ(partial["interrupted"], true);
  const auto done = partial["encounters"].get<std::uint64_t>();
  EXPECT_GE(done, 8u);
  EXPECT_LT(done, 40u);
  EXPECT_EQ(partial["encounters_covered"], nlohmann::json::array({0, done}));
  EXPECT_EQ(saa::testing::LineCount(records), static_cast<int>(2 * done)) << "records match the partial report";
  EXPECT_EQ(saa::testing::LineCount(journal), static_cast<int>(1 + done / 4)) << "every finished block is journaled";
  // The exact command to resume, printed for the user: run it.
  const std::string out = run.out();
  const std::size_t at = out.find("resume with: ");
  ASSERT_NE(at, std::string::npos) << out;
  const std::string command = out.substr(at + 13, out.find('\n', at) - at - 13);
  EXPECT_NE(command.find("--journal " + journal), std::string::npos);
  EXPECT_NE(command.find("--resume"), std::string::npos);
  const Result resumed = saa::testing::Shell(command + " 2>&1");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  const Result whole = Saa("campaign " + config + " --threads 2 --out " + dir + "/whole.json");
  ASSERT_EQ(whole.exit_code, 0) << whole.output;
  EXPECT_EQ(Comparable(nlohmann::json::parse(Slurp(report))), Comparable(nlohmann::json::parse(Slurp(dir + "/whole.json"))));
}

TEST(SaaHardening, SigintStopsTheCampaignWithAPartialReportAndTheResumeCommand) { InterruptAndResume(SIGINT, 130, "sigint"); }

TEST(SaaHardening, SigtermStopsTheCampaignWithAPartialReportAndTheResumeCommand) { InterruptAndResume(SIGTERM, 143, "sigterm"); }

TEST(SaaHardening, ASignalStopsTheEncountersInFlightWhichResumeFliesWhole) {
  const std::string dir = Dir("in_flight");
  // One block: an encounter of an hour for each of two avoiders, on two threads. A flight takes
  // about 0.6 s on the development VM; the signal lands 100 ms into both. Flights that ran on
  // to their end would finish the block and journal it.
  const std::string config = WriteTemp("in_flight.json", R"({"campaign": {"encounters": 1, "block_size": 1,
      "avoiders": ["none", "guidance"], "distribution": {"duration_s": 3600}}})");
  const std::string journal = dir + "/j.journal", report = dir + "/report.json";
  Background run({"campaign", config, "--threads", "2", "--journal", journal, "--out", report}, "in_flight");
  ASSERT_TRUE(WaitForLines(journal, 1)) << "the campaign never began its journal";
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  run.Signal(SIGINT);
  ASSERT_EQ(run.Wait(), 130) << run.err();
  EXPECT_NE(run.err().find("saa: interrupted by SIGINT"), std::string::npos) << run.err();
  const nlohmann::json partial = nlohmann::json::parse(Slurp(report));
  EXPECT_EQ(partial["interrupted"], true);
  EXPECT_EQ(partial["encounters"], 0) << "a stopped flight has no record";
  EXPECT_EQ(saa::testing::LineCount(journal), 1) << "nor a journal entry: only the header";
  const Result resumed = Saa("campaign " + config + " --journal " + journal + " --resume --out " + report);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  const Result whole = Saa("campaign " + config + " --out " + dir + "/whole.json");
  ASSERT_EQ(whole.exit_code, 0) << whole.output;
  EXPECT_EQ(Comparable(nlohmann::json::parse(Slurp(report))), Comparable(nlohmann::json::parse(Slurp(dir + "/whole.json"))));
}

TEST(SaaHardening, ASecondSignalExitsAtOnceLeavingAValidJournalAndNoTemporaryFiles) {
  const std::string dir = Dir("twice");
  // The records go to a FIFO that nobody reads: the campaign journals its blocks, then blocks
  // opening the FIFO to write their records, and is still blocked there after the first signal
  // asked it to stop. So the second signal finds it at work, whatever the machine's speed.
  const std::string config = WriteTemp("twice.json", R"({"campaign": {"encounters": 3, "block_size": 1,
      "avoiders": ["guidance"], "distribution": {"duration_s": 20}}})");
  const std::string fifo = Dir("twice_fifo") + "/records.pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string journal = dir + "/j.journal", report = dir + "/report.json";
  Background run({"campaign", config, "--threads", "1", "--journal", journal, "--out", report, "--records", fifo}, "twice");
  ASSERT_TRUE(WaitForLines(journal, 2)) << "the campaign never journaled a block";
  run.Signal(SIGINT);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  run.Signal(SIGINT);
  EXPECT_EQ(run.Wait(), 130);
  EXPECT_EQ(run.err().find("saa: interrupted by SIGINT"), std::string::npos) << "it finished instead of quitting: " << run.err();
  EXPECT_FALSE(fs::exists(report));
  EXPECT_EQ(Entries(dir), 1) << "only the journal: the report's temporary file was removed";
  // The journal is whole: resuming the part it holds reads it all and runs nothing.
  const int blocks = saa::testing::LineCount(journal) - 1;
  ASSERT_GE(blocks, 1);
  const Result resumed = Saa("campaign " + config + " --encounters " + std::to_string(blocks) + " --journal " + journal +
                             " --resume --out " + report);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(resumed.output.find("warning"), std::string::npos) << resumed.output;
  EXPECT_NE(resumed.output.find(std::to_string(blocks) + " encounters (" + std::to_string(blocks) + " from the journal)"),
            std::string::npos)
      << resumed.output;
}

}  // namespace

namespace {

TEST(SaaHardening, AnInterruptedReplayLeavesNoTemporaryFiles) {
  const std::string dir = Dir("replay_signal");
  // An hour of flight: seconds of work, so that the signal lands during the flight.
  const std::string config = WriteTemp("replay_hour.json", R"({"scenario": {"duration_s": 3600}})");
  Background run({"replay", config, "--trace", dir + "/trace.csv", "--json", dir + "/summary.json"}, "replay_signal");
  // The outputs' temporary files exist from the start; wait for them, then interrupt.
  for (int i = 0; i < 2000 && Entries(dir) < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(Entries(dir), 2) << "the replay did not open its outputs";
  run.Signal(SIGINT);
  EXPECT_EQ(run.Wait(), 130);
  EXPECT_EQ(Entries(dir), 0) << "temporary files were left behind";
}

}  // namespace
