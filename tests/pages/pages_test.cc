#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "engine/json_input.h"
#include "pages/flight.h"
#include "pages/page.h"
#include "pages/report_page.h"
#include "reports/replay.h"

namespace saa::pages {
namespace {

using engine::EventType;
using json = nlohmann::ordered_json;

engine::Config PaperWithGuidance() {
  engine::Config c;  // the paper's Section VI scenario
  c.avoider.name = "guidance";
  return c;
}

// At a rate far below the step rate, the recorder must still hold each closest approach and
// every event's instant: the plotted minimum is then the reported one, bit for bit.
TEST(FlightRecorder, HoldsTheReportedMinimaAndEveryEventAtAnyRate) {
  const engine::Config c = PaperWithGuidance();
  const engine::RunMetrics truth = reports::RunReplay(c);
  for (double rate : {100.0, 5.0, 0.5}) {
    const Flight f = FlyAndRecord(c, rate);
    ASSERT_EQ(f.metrics.events.size(), truth.events.size()) << "the recorder changed the flight";
    ASSERT_EQ(f.metrics.objects.size(), 2u);
    for (std::size_t i = 0; i < truth.objects.size(); ++i) {
      EXPECT_EQ(f.metrics.objects[i].min_rd_m, truth.objects[i].min_rd_m);
      const auto lowest = std::min_element(f.samples.begin(), f.samples.end(), [&](const FlightSample& a, const FlightSample& b) {
        return a.objects[i].rd_m < b.objects[i].rd_m;
      });
      EXPECT_EQ(lowest->objects[i].rd_m, truth.objects[i].min_rd_m) << "object " << i + 1 << " at " << rate << " Hz";
      EXPECT_EQ(lowest->t_s, truth.objects[i].t_min_rd_s);
    }
    std::set<double> times;
    for (std::size_t k = 0; k < f.samples.size(); ++k) {
      if (k > 0) {
        EXPECT_LT(f.samples[k - 1].t_s, f.samples[k].t_s) << "samples out of order at " << k;
      }
      times.insert(f.samples[k].t_s);
    }
    for (const engine::Event& e : truth.events) EXPECT_TRUE(times.count(e.t_s)) << "no sample at the event at " << e.t_s;
    EXPECT_EQ(f.samples.front().t_s, 0.0);
    EXPECT_EQ(f.samples.back().t_s, truth.end_time_s);
  }
  // 100 Hz: every 10th step, plus the few event and minimum steps in between.
  const Flight f = FlyAndRecord(c, 100.0);
  EXPECT_GE(f.samples.size(), 3001u);
  EXPECT_LE(f.samples.size(), 3001u + truth.events.size() + 2);
}

TEST(FlightDatasets, ModeBandsAndThreatWindowsAreTheEventLog) {
  const Flight f = FlyAndRecord(PaperWithGuidance(), 20.0);
  const json d = FlightDatasets(f, "t");
  std::vector<engine::Event> modes;
  for (const engine::Event& e : f.metrics.events) {
    if (e.type == EventType::kMode) modes.push_back(e);
  }
  ASSERT_FALSE(modes.empty()) << "guidance takes over in the paper scenario";
  const json& bands = d["t_modes"];
  ASSERT_EQ(bands.size(), modes.size() + 1);
  EXPECT_EQ(bands[0]["t0"], 0.0);
  EXPECT_EQ(bands[0]["mode"], "PILOT");
  for (std::size_t i = 0; i < modes.size(); ++i) {
    EXPECT_EQ(bands[i]["t1"], modes[i].t_s);
    EXPECT_EQ(bands[i + 1]["t0"], modes[i].t_s);
    EXPECT_EQ(bands[i + 1]["mode"], std::string(engine::ToString(modes[i].mode)));
  }
  EXPECT_EQ(bands.back()["t1"], f.metrics.end_time_s);
  // Threat windows: object 1's first opens at its first threat; each closes at a threat_off.
  double first = INFINITY;
  for (const json& w : d["t_threats"]) {
    EXPECT_LT(w["t0"].get<double>(), w["t1"].get<double>());
    if (w["object"] == "object 1") first = std::min(first, w["t0"].get<double>());
  }
  EXPECT_EQ(first, f.metrics.objects[0].first_threat_s);
  // The R_d series per object holds the reported minimum exactly.
  for (std::size_t i = 0; i < 2; ++i) {
    double lowest = INFINITY;
    for (const json& r : d["t_objects"]) {
      if (r["object"] == "object " + std::to_string(i + 1)) lowest = std::min(lowest, r["rd"].get<double>());
    }
    EXPECT_EQ(lowest, f.metrics.objects[i].min_rd_m);
  }
  // The path's segments change colour exactly where the mode changes.
  std::set<int> segments;
  for (const json& p : d["t_path"]) segments.insert(p["seg"].get<int>());
  std::size_t changes = 0;
  for (std::size_t k = 1; k < f.samples.size(); ++k) changes += f.samples[k].mode != f.samples[k - 1].mode;
  EXPECT_EQ(segments.size(), changes + 1);
}

TEST(FlightInstants, ShowTheFirstThreatsClosestApproachesAndModeChanges) {
  const Flight f = FlyAndRecord(PaperWithGuidance(), 20.0);
  const std::vector<Instant> at = FlightInstants(f);
  const auto has = [&](double t, const std::string& label) {
    return std::any_of(at.begin(), at.end(), [&](const Instant& i) { return i.t_s == t && i.label == label; });
  };
  EXPECT_TRUE(has(f.metrics.objects[0].first_threat_s, "first threat, object 1"));
  EXPECT_TRUE(has(f.metrics.objects[0].t_min_rd_s, "closest approach, object 1"));
  EXPECT_TRUE(has(f.metrics.objects[1].t_min_rd_s, "closest approach, object 2"));
  EXPECT_TRUE(std::is_sorted(at.begin(), at.end(), [](const Instant& a, const Instant& b) { return a.t_s < b.t_s; }));
  // At each instant: the four zone circles around the UAV and one footprint per object, of
  // their radii; the field of view and the blind sector.
  const json d = FlightDatasets(f, "t");
  std::map<std::string, double> circles;
  for (const json& r : d["t_circles"]) {
    if (r["instant"] == 0) circles[r["ring"].get<std::string>()] = r["r"].get<double>();
  }
  EXPECT_EQ(circles.size(), 4u + 2u);
  EXPECT_EQ(circles["γ1 (D)"], f.config.zones.gamma1_m);
  EXPECT_EQ(circles["γ4 (Ω)"], f.config.zones.gamma4_m);
  EXPECT_EQ(circles["object 2"], f.config.scenario.objects[1].radius_m);
  std::set<std::string> sectors;
  for (const json& r : d["t_sectors"]) {
    if (r["instant"] == 0) sectors.insert(r["ring"].get<std::string>());
  }
  EXPECT_EQ(sectors, (std::set<std::string>{"LIDAR field of view", "blind sector"}));
}

// The replay page marks the critical object's milestones: the paper scenario's pilot alone
// flies into object 1, alerted at the first evaluation after t1 = 3.112 s.
TEST(FlightMilestones, AreTheCriticalObjectsRecordedMilestonesInOrder) {
  engine::Config c;
  c.perception.mode = engine::PerceptionMode::kGroundTruth;
  const Flight f = FlyAndRecord(c, 20.0);
  const json rows = FlightDatasets(f, "m")["m_milestones"];
  ASSERT_GE(rows.size(), 3u);
  const auto at = [&](const std::string& what) {
    for (const json& r : rows) {
      if (r["label"].get<std::string>().find(what) != std::string::npos) return r["t"].get<double>();
    }
    return std::nan("");
  };
  EXPECT_EQ(at("object 1: alert"), f.metrics.objects[0].first_threat_s);
  EXPECT_GE(at("object 1: alert"), 3.112);
  EXPECT_EQ(at("object 1: collision"), f.metrics.objects[0].first_collision_s);
  EXPECT_EQ(at("object 1: confirmed track"), 0.0) << "ground truth holds it from the start";
  for (std::size_t i = 1; i < rows.size(); ++i) EXPECT_LE(rows[i - 1]["t"].get<double>(), rows[i]["t"].get<double>());
}

TEST(HistogramCdf, IsTheCumulativeShareAtEachEdge) {
  const nlohmann::json h = {{"lo", -1.0}, {"width", 0.5}, {"log10", false}, {"counts", {1, 0, 2, 1}}, {"underflow", 1}, {"overflow", 0}};
  const std::vector<CdfPoint> p = HistogramCdf(h, "test", "/h");
  const std::vector<std::pair<double, double>> expected = {{-1.0, 0.2}, {-0.5, 0.4}, {0.0, 0.4}, {0.5, 0.8}, {1.0, 1.0}};
  ASSERT_EQ(p.size(), expected.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    EXPECT_DOUBLE_EQ(p[i].x, expected[i].first);
    EXPECT_DOUBLE_EQ(p[i].f, expected[i].second);
  }
}

TEST(HistogramCdf, KeepsOnlyTheEdgesWhereTheLineBendsAndMapsLogBins) {
  const nlohmann::json h = {{"lo", 0.0}, {"width", 1.0}, {"log10", true}, {"counts", {0, 0, 3, 0, 0}}, {"underflow", 0}, {"overflow", 1}};
  const std::vector<CdfPoint> p = HistogramCdf(h, "test", "/h");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_DOUBLE_EQ(p[0].x, 100.0);  // 10^2
  EXPECT_DOUBLE_EQ(p[0].f, 0.0);
  EXPECT_DOUBLE_EQ(p[1].x, 1000.0);
  EXPECT_DOUBLE_EQ(p[1].f, 0.75);  // the overflow stays above every edge
}

TEST(HistogramCdf, MalformedHistogramsAreInputErrorsNamingThePointer) {
  const auto message = [](nlohmann::json h) {
    try {
      HistogramCdf(h, "r.json", "/avoiders/none/min_rd_m/histogram");
    } catch (const engine::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const nlohmann::json good = {{"lo", 0.0}, {"width", 1.0}, {"log10", false}, {"counts", {1}}, {"underflow", 0}, {"overflow", 0}};
  nlohmann::json h = good;
  h["width"] = 0.0;
  EXPECT_NE(message(h).find("r.json: /avoiders/none/min_rd_m/histogram: needs a finite lo and a width > 0"), std::string::npos);
  h = good;
  h["counts"] = {1, -2};
  EXPECT_NE(message(h).find("/histogram/counts/1: must be a count"), std::string::npos);
  h = good;
  h.erase("underflow");
  EXPECT_NE(message(h).find("/histogram/underflow: missing"), std::string::npos);
}

// Data and titles cannot end the page's scripts early or inject markup.
TEST(Page, DataAndTextCannotBreakOutOfThePage) {
  Page page("a <b>title</b>", "subtitle");
  const std::string hostile = "</script><script>alert(1)</script><!--";
  page.AddData({{"d", {{{"label", hostile}}}}});
  page.Add({"</h2><script>x()</script>", "", {{"fig", "t", {{"data", {{"name", "d"}}}, {"mark", "point"}}}}, ""});
  const std::string html = page.Html();
  const std::string open = "<script type=\"application/json\" id=\"saa-data\">";
  const std::size_t at = html.find(open);
  ASSERT_NE(at, std::string::npos);
  const std::size_t end = html.find("</script>", at);
  const nlohmann::json doc = nlohmann::json::parse(html.substr(at + open.size(), end - at - open.size()));
  EXPECT_EQ(doc["datasets"]["d"][0]["label"], hostile);
  EXPECT_EQ(html.find("alert(1)</script>"), std::string::npos);
  EXPECT_EQ(html.find("<script>x()"), std::string::npos);
  EXPECT_NE(html.find("&lt;/h2&gt;&lt;script&gt;x()"), std::string::npos);
  EXPECT_THROW(page.AddData({{"d", json::array()}}), std::logic_error);
}

}  // namespace
}  // namespace saa::pages
