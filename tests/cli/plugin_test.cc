// Avoider plugins end to end: `saa … --plugin LIB.so` loads avoiders built the way a user builds
// one (saa_add_avoider_plugin), runs them like the built-ins, records where they came from, and
// refuses every bad plugin before any work. `saa check-avoider` passes the example and fails
// each deliberately broken avoider on exactly the property it breaks.

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "testing/files.h"
#include "testing/reports.h"
#include "testing/saa_cli.h"

namespace {

using nlohmann::json;
using saa::testing::FreshDir;
using saa::testing::Saa;
using saa::testing::Slurp;

std::string Plugin(const std::string& name) { return std::string(SAA_PLUGIN_DIR) + "/lib" + name + ".so"; }

// The verdict lines of a check-avoider run: property -> PASS/FAIL.
std::map<std::string, std::string> Verdicts(const std::string& output) {
  std::map<std::string, std::string> v;
  std::istringstream in(output);
  for (std::string l; std::getline(in, l);) {
    if (l.rfind("  PASS  ", 0) != 0 && l.rfind("  FAIL  ", 0) != 0) continue;
    std::istringstream words(l);
    std::string verdict, property;
    words >> verdict >> property;
    v[property] = verdict;
  }
  return v;
}

const std::vector<std::string> kProperties = {"name",  "defaults",      "bounded", "deterministic", "pilot",
                                              "reacts", "reset", "no_exceptions", "head_on", "paper_scenario"};

TEST(SaaPlugin, TheExampleAvoiderPassesTheContract) {
  const auto r = Saa("check-avoider brake_and_turn --plugin " + Plugin("brake_and_turn"));
  EXPECT_EQ(r.exit_code, 0) << r.output;
  const auto v = Verdicts(r.output);
  ASSERT_EQ(v.size(), kProperties.size()) << r.output;
  for (const std::string& p : kProperties) EXPECT_EQ(v.at(p), "PASS") << p << "\n" << r.output;
  EXPECT_NE(r.output.find("passes all 10 properties"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("sha256 " + saa::testing::Shell("sha256sum " + Plugin("brake_and_turn")).output.substr(0, 64)),
            std::string::npos)
      << "check-avoider names the plugin by the hash sha256sum prints\n" << r.output;
}

// Each planted fault, its plugin and the property it breaks: the three deliberately broken
// avoiders, and seven with the ordinary faults of real avoiders (tests/plugins/realistic_faults.cc).
struct Planted {
  std::string plugin, avoider, property;
};
const std::vector<Planted> kPlanted = {
    {"broken", "broken_nan", "bounded"},
    {"broken", "broken_throws", "no_exceptions"},
    {"broken", "broken_reset", "reset"},
    {"faults", "fault_polar_pilot", "pilot"},
    {"faults", "fault_float_direction", "bounded"},
    {"faults", "fault_static_object", "bounded"},
    {"faults", "fault_side_latch", "reset"},
    {"faults", "fault_first_input", "deterministic"},
    {"faults", "fault_threat_buffer", "no_exceptions"},
    {"faults", "fault_track_table", "no_exceptions"},
};

// Checks every planted fault with `options`: each fails exactly its property, the verdicts in
// the JSON say the same, and the counterexample's command reproduces the failure, which the
// fault-free example passes.
void ExpectEachPlantedFaultCaught(const std::string& options, bool replay, const std::string& test) {
  for (const Planted& f : kPlanted) {
    SCOPED_TRACE(f.avoider + options);
    const std::string dir = FreshDir(test + "_" + f.avoider);  // the tests run side by side
    const std::string out = dir + "/check.json";
    const auto r =
        Saa("check-avoider " + f.avoider + " --plugin " + Plugin(f.plugin) + options + " --case-dir " + dir + " --json " + out);
    EXPECT_EQ(r.exit_code, 1) << r.output;
    const auto v = Verdicts(r.output);
    ASSERT_EQ(v.size(), kProperties.size()) << r.output;
    for (const std::string& p : kProperties) EXPECT_EQ(v.at(p), p == f.property ? "FAIL" : "PASS") << p << "\n" << r.output;
    const json j = json::parse(Slurp(out));
    EXPECT_EQ(j["schema"], "saa.check_avoider");
    EXPECT_FALSE(j["passed"].get<bool>());
    for (const json& p : j["properties"]) {
      EXPECT_EQ(p["pass"].get<bool>(), p["property"] != f.property) << p.dump();
      EXPECT_GT(p["cases"].get<int>(), 0) << p.dump();
      if (p["property"] != f.property) {
        EXPECT_TRUE(p["counterexample"].is_null());
      }
    }
    EXPECT_EQ(j["plugins"][0]["name"], f.plugin);
    if (!replay) continue;
    const json failed =
        *std::find_if(j["properties"].begin(), j["properties"].end(), [&](const json& p) { return p["property"] == f.property; });
    ASSERT_TRUE(failed["reproduce"].is_string()) << failed.dump();
    const std::string command = failed["reproduce"].get<std::string>();
    ASSERT_EQ(command.rfind("saa check-avoider " + f.avoider + " --plugin ", 0), 0u) << command;
    const auto again = Saa(command.substr(4));
    EXPECT_EQ(again.exit_code, 1) << command << "\n" << again.output;
    EXPECT_NE(again.output.find("  FAIL  " + f.property), std::string::npos) << again.output;
    const json c = json::parse(Slurp(failed["counterexample"].get<std::string>()));
    EXPECT_EQ(c["schema"], "saa.avoider_case");
    EXPECT_EQ(c["property"], f.property);
    if (c.value("variant", "") == "process") continue;  // it holds the faulty build's outputs: only that build replays it
    const auto fixed = Saa("check-avoider brake_and_turn --plugin " + Plugin("brake_and_turn") + " --case " +
                           failed["counterexample"].get<std::string>());
    EXPECT_EQ(fixed.exit_code, 0) << fixed.output;
  }
}

TEST(SaaPlugin, EachPlantedFaultFailsExactlyItsPropertyAndReplays) { ExpectEachPlantedFaultCaught("", true, "planted"); }

// The measured claim of docs/plugins.md: every planted fault caught at the default settings on
// each of 20 seeds.
TEST(SaaPluginStatistical, EachPlantedFaultIsCaughtOnEverySeed) {
  for (int seed = 2; seed <= 21; ++seed) ExpectEachPlantedFaultCaught(" --seed " + std::to_string(seed), false, "planted_seeds");
}

TEST(SaaPlugin, TheSameSeedPrintsTheSameCheck) {
  const std::string a = FreshDir("same_seed_a"), b = FreshDir("same_seed_b");
  const std::string command = "check-avoider fault_side_latch --plugin " + Plugin("faults") + " --seed 7 --cases 500 --case-dir ";
  const auto first = Saa(command + a), second = Saa(command + b);
  EXPECT_EQ(first.exit_code, 1);
  std::string replaced = second.output;
  for (std::size_t at; (at = replaced.find(b)) != std::string::npos;) replaced.replace(at, b.size(), a);
  EXPECT_EQ(first.output, replaced);
  EXPECT_EQ(Slurp(a + "/fault_side_latch.reset.json"), Slurp(b + "/fault_side_latch.reset.json"));
  EXPECT_NE(first.output.find("seed 7, 500 cases"), std::string::npos) << first.output;
}

TEST(SaaPlugin, AMalformedCaseIsBadInput) {
  const std::string bad = saa::testing::WriteTemp("check_case_bad.json", R"({"schema": "saa.avoider_case", "property": "bounded",
      "inputs": [{"t_s": 0}]})");
  const auto r = Saa("check-avoider guidance --case " + bad);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(bad + ": /inputs/0/uav_position_m: missing"), std::string::npos) << r.output;
  const std::string verdicts = ::testing::TempDir() + "/check_case_verdicts.json";
  const auto both = Saa("check-avoider guidance --case " + bad + " --json " + verdicts);
  EXPECT_EQ(both.exit_code, 2) << both.output;
  EXPECT_NE(both.output.find("--json and --case-dir are for a whole check"), std::string::npos) << both.output;
  EXPECT_FALSE(std::filesystem::exists(verdicts));
}

TEST(SaaPlugin, CheckAvoiderChecksTheAvoiderAsConfigured) {
  const std::string p = " --plugin " + Plugin("brake_and_turn");
  // Crawling at 2 % of r_max, it keeps the contract but no longer gets out of the way.
  const std::string crawl = saa::testing::WriteTemp("check_crawl.json", R"({"avoider": {"brake_and_turn": {"speed_ratio": 0.02}}})");
  const auto r = Saa("check-avoider brake_and_turn " + crawl + p);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  const auto v = Verdicts(r.output);
  for (const std::string& property : kProperties) {
    EXPECT_EQ(v.at(property), property == "head_on" || property == "paper_scenario" ? "FAIL" : "PASS") << property;
  }
  // A bad section is bad input, named by file and pointer, before any check.
  const std::string bad = saa::testing::WriteTemp("check_bad.json", R"({"avoider": {"brake_and_turn": {"speed_ratio": 2}}})");
  const auto b = Saa("check-avoider brake_and_turn " + bad + p);
  EXPECT_EQ(b.exit_code, 2) << b.output;
  EXPECT_NE(b.output.find(bad + ": /avoider/brake_and_turn/speed_ratio = 2: must be in (0, 1]"), std::string::npos) << b.output;
  EXPECT_EQ(b.output.find("PASS"), std::string::npos) << b.output;
}

TEST(SaaPlugin, BuiltInAvoidersAreCheckedToo) {
  const auto guidance = Saa("check-avoider guidance");
  EXPECT_EQ(guidance.exit_code, 0) << guidance.output;
  // The pilot alone is no avoider: it keeps neither r_max nor anyone safe, and says so.
  const auto none = Saa("check-avoider none");
  EXPECT_EQ(none.exit_code, 1) << none.output;
  const auto v = Verdicts(none.output);
  for (const char* p : {"bounded", "reacts", "head_on", "paper_scenario"}) EXPECT_EQ(v.at(p), "FAIL") << p;
  for (const char* p : {"name", "defaults", "deterministic", "pilot", "reset", "no_exceptions"}) EXPECT_EQ(v.at(p), "PASS") << p;
  const auto unknown = Saa("check-avoider brake_and_turn");
  EXPECT_EQ(unknown.exit_code, 2) << unknown.output;
  EXPECT_NE(unknown.output.find("--plugin"), std::string::npos) << unknown.output;
}

// Every refusal exits 2 with its reason, before any work: no report is written.
TEST(SaaPlugin, BadPluginsAreRefusedBeforeAnyWork) {
  const std::string dir = FreshDir("bad_plugins");
  std::ofstream(dir + "/text.so") << "not a shared library\n";
  ASSERT_EQ(::mkfifo((dir + "/fifo.so").c_str(), 0600), 0);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {dir + "/missing.so", "no such plugin file"},
      {dir + "/fifo.so", "must be a regular file"},
      {dir, "must be a regular file"},
      {dir + "/text.so", "not a loadable shared library"},
      {Plugin("bad_no_entry"), "exports no saa_avoider_plugin() entry point"},
      {Plugin("bad_abi"), "plugin ABI version 99, but this saa loads version 1"},
      {Plugin("bad_version"), "built against saa 0.0.1, but this is saa"},
      {Plugin("bad_clash"), "avoider \"guidance\" of plugin \"bad_plugin\": the name is taken by a built-in avoider"},
      {Plugin("bad_defaults"), "does not build from its defaults: no usable defaults"},
  };
  for (const auto& [path, why] : cases) {
    SCOPED_TRACE(path);
    const std::string report = dir + "/report.json";
    const std::vector<std::string> commands = {"campaign --encounters 2 --out " + report, "check-avoider guidance", "replay",
                                               "defaults", "validate " + std::string(SAA_SOURCE_DIR) + "/configs/campaign_default.json"};
    for (const std::string& command : commands) {
      const auto r = Saa(command + " --plugin " + path);
      EXPECT_EQ(r.exit_code, 2) << command << "\n" << r.output;
      EXPECT_NE(r.output.find(why), std::string::npos) << command << "\n" << r.output;
      EXPECT_EQ(r.output.find("PASS"), std::string::npos) << "nothing may run\n" << r.output;
    }
    EXPECT_FALSE(std::filesystem::exists(report));
  }
  // The same plugin twice, or two plugins naming one avoider.
  const auto twice = Saa("defaults --plugin " + Plugin("brake_and_turn") + " --plugin " + Plugin("brake_and_turn"));
  EXPECT_EQ(twice.exit_code, 2);
  EXPECT_NE(twice.output.find("loaded already"), std::string::npos) << twice.output;
  std::filesystem::copy_file(Plugin("brake_and_turn"), dir + "/copy.so");
  const auto clash = Saa("defaults --plugin " + Plugin("brake_and_turn") + " --plugin " + dir + "/copy.so");
  EXPECT_EQ(clash.exit_code, 2);
  EXPECT_NE(clash.output.find("a plugin named \"brake_and_turn\" is loaded already"), std::string::npos) << clash.output;
}

TEST(SaaPlugin, APluginAvoiderIsConfiguredLikeABuiltInOne) {
  const std::string p = " --plugin " + Plugin("brake_and_turn");
  // saa defaults prints its section; the config reference documents its keys.
  const auto defaults = Saa("defaults" + p);
  ASSERT_EQ(defaults.exit_code, 0) << defaults.output;
  const json d = json::parse(defaults.output);
  EXPECT_EQ(d["avoider"]["brake_and_turn"], json::parse(R"({"away_share": 0.5, "speed_ratio": 1.0})"));
  const auto markdown = Saa("defaults --markdown" + p);
  EXPECT_NE(markdown.output.find("## `avoider.brake_and_turn`"), std::string::npos) << markdown.output;
  EXPECT_NE(markdown.output.find("| `speed_ratio` | number | 1 |  | in (0, 1] |"), std::string::npos) << markdown.output;
  EXPECT_NE(markdown.output.find("stop closing on the most urgent threat"), std::string::npos);
  // Its section is checked like any: an unknown key with the nearest known one, a broken rule.
  const std::string typo = saa::testing::WriteTemp("plugin_typo.json", R"({"avoider": {"name": "brake_and_turn",
      "brake_and_turn": {"away_shar": 1.0}}})");
  const auto t = Saa("validate " + typo + p);
  EXPECT_EQ(t.exit_code, 2);
  EXPECT_NE(t.output.find("/avoider/brake_and_turn/away_shar"), std::string::npos) << t.output;
  EXPECT_NE(t.output.find("did you mean \"away_share\""), std::string::npos) << t.output;
  const std::string range = saa::testing::WriteTemp("plugin_range.json", R"({"avoider": {"name": "brake_and_turn",
      "brake_and_turn": {"speed_ratio": 0}}})");
  const auto rr = Saa("validate " + range + p);
  EXPECT_EQ(rr.exit_code, 2);
  EXPECT_NE(rr.output.find("/avoider/brake_and_turn/speed_ratio"), std::string::npos) << rr.output;
  // And its settings take effect: half the speed changes the flight.
  const std::string slow = saa::testing::WriteTemp("plugin_slow.json", R"({"avoider": {"name": "brake_and_turn",
      "brake_and_turn": {"speed_ratio": 0.5}}})");
  const auto fast_replay = Saa("replay --avoider brake_and_turn" + p);
  const auto slow_replay = Saa("replay " + slow + p);
  ASSERT_EQ(fast_replay.exit_code, 0) << fast_replay.output;
  ASSERT_EQ(slow_replay.exit_code, 0) << slow_replay.output;
  EXPECT_NE(fast_replay.output.find("avoider brake_and_turn"), std::string::npos) << fast_replay.output;
  EXPECT_NE(fast_replay.output.substr(fast_replay.output.find('\n')), slow_replay.output.substr(slow_replay.output.find('\n')));
}

TEST(SaaPlugin, ACampaignFliesAPluginPairedWithTheBuiltInsOnAnyNumberOfThreads) {
  const std::string dir = FreshDir("plugin_campaign");
  const std::string args = "campaign --encounters 40 --avoiders none,guidance,brake_and_turn --plugin " + Plugin("brake_and_turn");
  const auto one = Saa(args + " --threads 1 --out " + dir + "/r1.json --records " + dir + "/rec1.jsonl");
  const auto two = Saa(args + " --threads 2 --out " + dir + "/r2.json --records " + dir + "/rec2.jsonl");
  ASSERT_EQ(one.exit_code, 0) << one.output;
  ASSERT_EQ(two.exit_code, 0) << two.output;
  EXPECT_NE(one.output.find("plugin: brake_and_turn from " + std::filesystem::canonical(Plugin("brake_and_turn")).string() +
                            ", sha256 "),
            std::string::npos)
      << one.output;
  const json r1 = json::parse(Slurp(dir + "/r1.json")), r2 = json::parse(Slurp(dir + "/r2.json"));
  EXPECT_EQ(saa::testing::Comparable(r1), saa::testing::Comparable(r2));
  // Record for record, apart from the solve times (wall-clock measurements).
  std::ifstream a(dir + "/rec1.jsonl"), b(dir + "/rec2.jsonl");
  int records = 0;
  for (std::string la, lb; std::getline(a, la) && std::getline(b, lb); ++records) {
    json ja = json::parse(la), jb = json::parse(lb);
    for (json* j : {&ja, &jb}) j->erase("solve_time_mean_us"), j->erase("solve_time_max_us");
    EXPECT_EQ(ja, jb) << records;
  }
  EXPECT_EQ(records, 120);
  // Paired: the plugin avoider has its induced/resolved counts against none, like any other.
  ASSERT_TRUE(r1["avoiders"].contains("brake_and_turn"));
  EXPECT_TRUE(r1["avoiders"]["brake_and_turn"].contains("resolved_collisions"));
  EXPECT_EQ(r1["avoiders"]["brake_and_turn"]["runs"], 40);
  // Where it came from.
  ASSERT_EQ(r1["plugins"].size(), 1u);
  EXPECT_EQ(r1["plugins"][0]["name"], "brake_and_turn");
  EXPECT_EQ(r1["plugins"][0]["path"], std::filesystem::canonical(Plugin("brake_and_turn")).string());
  EXPECT_EQ(r1["plugins"][0]["sha256"], saa::testing::Shell("sha256sum " + Plugin("brake_and_turn")).output.substr(0, 64));
  EXPECT_EQ(r1["plugins"][0]["avoiders"], json::array({"brake_and_turn"}));
  // A campaign without plugin avoiders records none, even with a plugin loaded.
  const auto builtin = Saa("campaign --encounters 2 --avoiders none --out " + dir + "/r3.json --plugin " + Plugin("brake_and_turn"));
  ASSERT_EQ(builtin.exit_code, 0) << builtin.output;
  EXPECT_EQ(json::parse(Slurp(dir + "/r3.json"))["plugins"], json::array());
}

TEST(SaaPlugin, ResumeRefusesAChangedPlugin) {
  const std::string dir = FreshDir("plugin_resume");
  const std::string lib = dir + "/libbrake_and_turn.so";
  std::filesystem::copy_file(Plugin("brake_and_turn"), lib);
  const std::string args = "campaign --encounters 128 --avoiders none,brake_and_turn --journal " + dir + "/j.jsonl --out " + dir +
                           "/r.json --plugin " + lib;
  const auto first = Saa(args + " --stop-after 64");
  ASSERT_EQ(first.exit_code, 0) << first.output;
  const json header = json::parse(Slurp(dir + "/j.jsonl").substr(0, Slurp(dir + "/j.jsonl").find('\n')));
  ASSERT_TRUE(header.contains("plugins")) << header.dump();
  EXPECT_EQ(header["plugins"][0]["name"], "brake_and_turn");
  // The same bytes under another path are the same plugin: resuming works.
  std::filesystem::copy_file(lib, dir + "/moved.so");
  const auto moved = Saa("campaign --encounters 128 --avoiders none,brake_and_turn --journal " + dir + "/j.jsonl --out " + dir +
                         "/r.json --plugin " + dir + "/moved.so --resume --stop-after 0");
  EXPECT_EQ(moved.exit_code, 0) << moved.output;
  // A rebuilt plugin (here: one more byte, which the dynamic linker ignores) is refused.
  std::ofstream(lib, std::ios::app) << '\n';
  const auto changed = Saa(args + " --resume");
  EXPECT_EQ(changed.exit_code, 2) << changed.output;
  EXPECT_NE(changed.output.find("a changed plugin would mix two avoiders' results"), std::string::npos) << changed.output;
}

}  // namespace
