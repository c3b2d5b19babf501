// saa replay --html and saa report: the data behind every plot is the replay's or the report's,
// and bad input writes no page. (tests/pages/browser_test.py draws the pages in Chromium.)

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "testing/saa_cli.h"

namespace {

using nlohmann::json;
using saa::testing::Entries;
using saa::testing::FreshDir;
using saa::testing::Result;
using saa::testing::Saa;
using saa::testing::Slurp;

// The datasets and figures a page carries, as its script element holds them.
json PageData(const std::string& path) {
  const std::string html = Slurp(path);
  const std::string open = "<script type=\"application/json\" id=\"saa-data\">";
  const std::size_t at = html.find(open);
  if (at == std::string::npos) return json();
  const std::size_t end = html.find("</script>", at);
  return json::parse(html.substr(at + open.size(), end - at - open.size()));
}

// The plotted CDF's value at x: straight between its points, flat beyond them.
double CdfAt(const std::vector<json>& points, double x) {
  if (x <= points.front()["x"].get<double>()) return points.front()["f"];
  for (std::size_t i = 1; i < points.size(); ++i) {
    const double x0 = points[i - 1]["x"], x1 = points[i]["x"], f0 = points[i - 1]["f"], f1 = points[i]["f"];
    if (x <= x1) return f0 + (f1 - f0) * (x - x0) / (x1 - x0);
  }
  return points.back()["f"];
}

TEST(SaaPages, TheReplayPagePlotsTheReplay) {
  const std::string dir = FreshDir("pages_replay");
  const Result r = Saa("replay --avoider guidance --html " + dir + "/paper.html --json " + dir + "/paper.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("page: " + dir + "/paper.html"), std::string::npos) << r.output;
  const json summary = json::parse(Slurp(dir + "/paper.json"));
  const json page = PageData(dir + "/paper.html");
  ASSERT_TRUE(page.is_object()) << "no data in the page";
  const json& d = page["datasets"];
  for (std::size_t i = 0; i < summary["objects"].size(); ++i) {
    const std::string name = "object " + std::to_string(i + 1);
    double lowest = INFINITY;
    for (const json& row : d["replay_objects"]) {
      if (row["object"] == name) lowest = std::min(lowest, row["rd"].get<double>());
    }
    EXPECT_EQ(lowest, summary["objects"][i]["min_rd_m"].get<double>()) << name;
  }
  // The paper scenario: object 1's first threat, as the replay logged it, opens its window and
  // is an instant of the top-down view.
  const double first_threat = summary["objects"][0]["first_threat_s"];
  EXPECT_EQ(d["replay_threats"][0]["object"], "object 1");
  EXPECT_EQ(d["replay_threats"][0]["t0"].get<double>(), first_threat);
  bool offered = false;
  for (const json& i : d["replay_instants"]) offered = offered || (i["label"] == "first threat, object 1" && i["t"] == first_threat);
  EXPECT_TRUE(offered);
  std::size_t mode_events = 0;
  for (const json& e : summary["events"]) mode_events += e["type"] == "mode";
  EXPECT_EQ(d["replay_modes"].size(), mode_events + 1);
  ASSERT_EQ(page["figures"].size(), 2u);
  EXPECT_EQ(page["figures"][0]["id"], "replay_flight");
  EXPECT_EQ(page["figures"][1]["id"], "replay_timeseries");
  // The page and the trace observe one flight: the trace is the one a plain replay writes.
  ASSERT_EQ(Saa("replay --avoider guidance --trace " + dir + "/plain.csv").exit_code, 0);
  ASSERT_EQ(Saa("replay --avoider guidance --trace " + dir + "/drawn.csv --html " + dir + "/again.html").exit_code, 0);
  EXPECT_EQ(Slurp(dir + "/drawn.csv"), Slurp(dir + "/plain.csv"));
  EXPECT_TRUE(Slurp(dir + "/again.html") == Slurp(dir + "/paper.html")) << "the same flight draws the same page, byte for byte";
}

TEST(SaaPages, TheReportPagePlotsTheReportAndFliesItsWorstEncountersAgain) {
  const std::string dir = FreshDir("pages_report");
  const std::string report = dir + "/report.json", records = dir + "/records.jsonl";
  ASSERT_EQ(Saa("campaign --encounters 64 --threads 2 --avoiders none,guidance,vo --out " + report + " --records " + records).exit_code, 0);
  const Result r = Saa("report " + report + " --html " + dir + "/report.html --records " + records + " --replays 1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const json rep = json::parse(Slurp(report));
  const json page = PageData(dir + "/report.html");
  const json& d = page["datasets"];
  ASSERT_EQ(d["report_rates"].size(), 3u);
  for (const json& rate : d["report_rates"]) {
    const json& a = rep["avoiders"][rate["avoider"].get<std::string>()];
    EXPECT_EQ(rate["value"], a["collision_rate"]);
    EXPECT_EQ(rate["lo"], a["collision_rate_ci95"][0]);
    EXPECT_EQ(rate["hi"], a["collision_rate_ci95"][1]);
  }
  for (const auto& [name, a] : rep["avoiders"].items()) {
    std::vector<json> cdf;
    for (const json& p : d["report_min_rd_cdf"]) {
      if (p["avoider"] == name) cdf.push_back(p);
    }
    ASSERT_FALSE(cdf.empty()) << name;
    ASSERT_EQ(a["errors"], 0);
    // R_d < 0 is a collision: the CDF of min R_d at 0, from the histogram, is the collision rate.
    EXPECT_NEAR(CdfAt(cdf, 0.0), a["collision_rate"].get<double>(), 1e-12) << name;
    EXPECT_EQ(cdf.back()["f"], 1.0);
  }
  // Why it fails: the cause bars are the report's cause counts, and each cause's worst run is
  // listed with its replay command.
  std::uint64_t bars = 0;
  for (const json& bar : d["report_causes"]) {
    const json& c = rep["avoiders"][bar["avoider"].get<std::string>()]["causes"][bar["cause"].get<std::string>()];
    EXPECT_EQ(bar["count"], c[bar["kind"] == "collisions" ? "collisions" : "near_misses"]) << bar;
    bars += bar["count"].get<std::uint64_t>();
  }
  std::uint64_t counted = 0;
  for (const auto& [name, a] : rep["avoiders"].items()) {
    counted +=
        a["collisions"].get<std::uint64_t>() + a["failed_runs"].get<std::uint64_t>() + a["near_misses"].get<std::uint64_t>();
  }
  EXPECT_EQ(bars, counted);
  EXPECT_NE(Slurp(dir + "/report.html").find("Each cause's worst run"), std::string::npos);
  // The worst encounter of each avoider, by min R_d from the records, is flown again: its
  // plotted minimum is the record's.
  std::map<std::string, double> worst;
  std::ifstream in(records);
  for (std::string line; std::getline(in, line);) {
    const json rec = json::parse(line);
    const std::string name = rec["avoider"];
    if (!worst.count(name) || rec["min_rd_m"].get<double>() < worst[name]) worst[name] = rec["min_rd_m"];
  }
  for (const auto& [name, min_rd] : worst) {
    double lowest = INFINITY;
    bool found = false;
    for (const auto& [key, rows] : d.items()) {
      if (key.rfind("worst_" + name + "_", 0) != 0 || key.size() < 8 || key.substr(key.size() - 8) != "_objects") continue;
      found = true;
      for (const json& row : rows) lowest = std::min(lowest, row["rd"].get<double>());
    }
    EXPECT_TRUE(found) << "no replay of " << name << "'s worst encounter";
    EXPECT_EQ(lowest, min_rd) << name;
  }
}

TEST(SaaPages, SampleReadsTheCampaignFromAReport) {
  const std::string dir = FreshDir("pages_sample");
  ASSERT_EQ(Saa("campaign --encounters 4 --avoiders none --out " + dir + "/r.json").exit_code, 0);
  const Result from_report = Saa("sample " + dir + "/r.json --encounter 3");
  const Result from_default = Saa("sample --encounter 3");
  ASSERT_EQ(from_report.exit_code, 0) << from_report.output;
  // The same encounter; only the campaign's hash differs (the report's has 4 encounters).
  json a = json::parse(from_report.output), b = json::parse(from_default.output);
  EXPECT_NE(a["encounter_model"]["campaign_hash"], b["encounter_model"]["campaign_hash"]);
  for (json* j : {&a, &b}) j->erase("description"), (*j)["encounter_model"].erase("campaign_hash");
  EXPECT_EQ(a, b);
}

// A falsification report's page: the convergence curves are the report's, each instance's
// own, and the kept encounters replay (saa sample --worst) to their scores.
TEST(SaaPages, TheFalsificationPagePlotsTheSearchAndItsWorstReplayToTheirScores) {
  const std::string dir = FreshDir("pages_falsify");
  Result r = Saa("falsify --avoider guidance --budget 120 --starts 3 --keep 3 --threads 2 --out " + dir + "/f.json --html " + dir +
                 "/f.html --replays 1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("page: " + dir + "/f.html"), std::string::npos) << r.output;
  const json f = json::parse(Slurp(dir + "/f.json"));
  const json page = PageData(dir + "/f.html");
  ASSERT_TRUE(page.is_object()) << "no data in the page";
  // The search's curve, point for point, at the evaluations it was taken.
  const json& search = page["datasets"]["falsify_search"];
  ASSERT_EQ(search.size(), f["curve"]["best_objective"].size());
  EXPECT_EQ(search.back()["best"], f["best_objective"]);
  EXPECT_EQ(search.back()["evaluation"], f["runs"]);
  // Each instance's own curve never rises, ends at the best of its own evaluations, and the
  // instances' evaluations add up to the search's.
  ASSERT_EQ(f["curve"]["instances"].size(), 3u);
  std::uint64_t evaluations = 0;
  double best = INFINITY;
  for (const json& c : f["curve"]["instances"]) {
    evaluations += c["evaluations"].get<std::uint64_t>();
    const json& b = c["best_objective"];
    for (std::size_t i = 1; i < b.size(); ++i) EXPECT_LE(b[i].get<double>(), b[i - 1].get<double>());
    best = std::min(best, b.back().get<double>());
    for (const json& w : f["worst"]) {
      if (w["instance"] == c["instance"]) {
        EXPECT_GE(w["objective"].get<double>(), b.back().get<double>());
      }
    }
  }
  EXPECT_EQ(evaluations, f["runs"].get<std::uint64_t>());
  EXPECT_EQ(best, f["best_objective"].get<double>());
  std::size_t rows = 0;
  for (const json& c : f["curve"]["instances"]) rows += c["best_objective"].size();
  EXPECT_EQ(page["datasets"]["falsify_instances"].size(), rows);
  // The first kept encounter is drawn, flown again; every kept one replays to its score.
  EXPECT_TRUE(page["datasets"].contains("worst_1_guidance_objects"));
  EXPECT_FALSE(page["datasets"].contains("worst_2_guidance_objects")) << "--replays 1";
  for (std::size_t rank = 1; rank <= f["worst"].size(); ++rank) {
    const std::string config = dir + "/worst_" + std::to_string(rank) + ".json";
    r = saa::testing::Shell(std::string(SAA_BINARY) + " sample " + dir + "/f.json --worst " + std::to_string(rank) + " > " + config);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = Saa("replay " + config + " --avoider guidance --json " + dir + "/replayed.json");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const json replayed = json::parse(Slurp(dir + "/replayed.json"));
    double lowest = INFINITY;
    for (const json& o : replayed["objects"]) lowest = std::min(lowest, o["min_rd_m"].get<double>());
    EXPECT_EQ(lowest, f["worst"][rank - 1]["score"].get<double>()) << "rank " << rank;
  }
  // saa report draws the same page from the report.
  r = Saa("report " + dir + "/f.json --html " + dir + "/again.html --replays 1");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(PageData(dir + "/again.html"), page);
  // A kept encounter that is not there, and a damaged report, are bad input.
  r = Saa("sample " + dir + "/f.json --worst 4");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--worst 4: the report keeps 3 encounter(s), ranked from 1"), std::string::npos) << r.output;
  json damaged = f;
  damaged["worst"][1].erase("config");
  std::ofstream(dir + "/damaged.json") << damaged.dump();
  r = Saa("report " + dir + "/damaged.json --html " + dir + "/damaged.html");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("/worst/1/config: must be a scenario config"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(dir + "/damaged.html"));
}

TEST(SaaPages, BadReportsAreBadInputsAndWriteNoPage) {
  const std::string dir = FreshDir("pages_bad");
  ASSERT_EQ(Saa("campaign --encounters 4 --avoiders none --out " + dir + "/good.json").exit_code, 0);
  ASSERT_EQ(Saa("replay --json " + dir + "/replay.json").exit_code, 0);
  const std::string good = Slurp(dir + "/good.json");
  json versioned = json::parse(good);
  versioned["version"] = 2;
  json no_counts = json::parse(good);
  no_counts["avoiders"]["none"]["min_rd_m"]["histogram"].erase("counts");
  json bad_count = json::parse(good);
  bad_count["avoiders"]["none"]["solve_time_us"]["histogram"]["counts"][3] = -1;
  const struct {
    std::string name, content, message;
  } cases[] = {
      {"truncated", good.substr(0, good.size() / 2), "truncated.json"},
      {"replay", Slurp(dir + "/replay.json"), "/schema: \"saa.replay\": saa report draws saa.report"},
      {"unknown_schema", R"({"schema": "saa.other", "version": 1})", "/schema: \"saa.other\""},
      {"version", versioned.dump(), "/version: this saa reads report version 1"},
      {"no_counts", no_counts.dump(), "/avoiders/none/min_rd_m/histogram/counts: missing"},
      {"bad_count", bad_count.dump(), "/avoiders/none/solve_time_us/histogram/counts/3: must be a count"},
      {"not_json", "hello", "not_json.json"},
  };
  for (const auto& c : cases) {
    const std::string in = dir + "/" + c.name + ".json", out_dir = FreshDir("pages_bad_out");
    std::ofstream(in) << c.content;
    const Result r = Saa("report " + in + " --html " + out_dir + "/page.html");
    EXPECT_EQ(r.exit_code, 2) << c.name << ": " << r.output;
    EXPECT_NE(r.output.find(c.message), std::string::npos) << c.name << ": " << r.output;
    EXPECT_EQ(Entries(out_dir), 0) << c.name << ": a page or a temporary file was left";
  }
  // Options that cannot work are refused before any work.
  const std::string out_dir = FreshDir("pages_bad_out");
  Result r = Saa("report " + dir + "/good.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("give --html FILE, --figures DIR or both"), std::string::npos) << r.output;
  r = Saa("report " + dir + "/good.json --figures " + dir + "/good.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("not a directory"), std::string::npos) << r.output;
  r = Saa("replay --html " + out_dir + "/p.html --figures " + out_dir + " --format jpeg");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--format jpeg: png, svg or png,svg"), std::string::npos) << r.output;
  r = Saa("report " + dir + "/good.json --html " + dir + "/good.json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("is the report itself"), std::string::npos) << r.output;
  EXPECT_EQ(Slurp(dir + "/good.json"), good);
  EXPECT_EQ(Entries(out_dir), 0);
}

}  // namespace
