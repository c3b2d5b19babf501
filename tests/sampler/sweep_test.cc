#include "sampler/sweep.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "engine/config.h"
#include "sampler/sampler.h"

namespace saa::sampler {
namespace {

using json = nlohmann::json;

SweepConfig Read(const std::string& text) { return SweepFromJson(json::parse(text), "sweep.json"); }

// The ConfigError a sweep raises: its message.
std::string ErrorOf(const std::string& text) {
  try {
    Read(text);
  } catch (const engine::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Sweep, AGridIsEveryCombinationTheLastAxisFastest) {
  const SweepConfig s = Read(R"({"sweep": {"avoiders": ["guidance"], "encounters": 10, "axes": [
      {"pointer": "/zones/ttc_threshold_s", "values": [2, 4, 6]},
      {"name": "g2", "pointer": "/zones/gamma2_m", "from": 15, "to": 25, "count": 2}]}})");
  ASSERT_EQ(s.points.size(), 6u);
  EXPECT_EQ(s.axes[0].name, "ttc_threshold_s");
  EXPECT_EQ(s.axes[1].name, "g2");
  EXPECT_EQ(s.base.avoiders, (std::vector<std::string>{"none", "guidance"}));
  for (std::size_t i = 0; i < 6; ++i) {
    const SweepPoint& p = s.points[i];
    EXPECT_EQ(p.grid, (std::vector<std::size_t>{i / 2, i % 2}));
    EXPECT_DOUBLE_EQ(p.campaign.base.zones.ttc_threshold_s, 2.0 + 2.0 * static_cast<double>(i / 2));
    EXPECT_DOUBLE_EQ(p.campaign.base.zones.gamma2_m, i % 2 == 0 ? 15.0 : 25.0);
    EXPECT_EQ(p.campaign.encounters, 10u);
    EXPECT_EQ(p.campaign.avoiders, s.base.avoiders);
  }
}

TEST(Sweep, APointThatSetsTheBaseValuesIsTheBaseCampaign) {
  const SweepConfig s = Read(R"({"sweep": {"axes": [{"pointer": "/zones/gamma2_m", "values": [21.5, 25]}]}})");
  CampaignConfig base = DefaultCampaign();
  EXPECT_EQ(s.points[0].campaign, base);  // the default campaign flies none first already
  EXPECT_NE(s.points[1].campaign, base);
}

TEST(Sweep, EveryPointFliesTheSameEncountersWhenNoAxisTouchesTheModel) {
  const SweepConfig s = Read(R"({"sweep": {"encounters": 20, "axes": [
      {"pointer": "/perception/lidar/range_max_m", "values": [15, 30]},
      {"pointer": "/zones/gamma2_m", "from": 15, "to": 25, "count": 2}]}})");
  for (std::uint64_t k = 0; k < 20; ++k) {
    const engine::Config a = SampleEncounter(s.points[0].campaign, k);
    for (const SweepPoint& p : s.points) {
      const engine::Config b = SampleEncounter(p.campaign, k);
      EXPECT_EQ(a.scenario, b.scenario) << "encounter " << k;
      EXPECT_EQ(a.sim.seed, b.sim.seed);
    }
  }
}

TEST(Sweep, ALogRangeIsEvenInLogWithExactEnds) {
  const SweepConfig s = Read(R"({"sweep": {"axes": [
      {"pointer": "/perception/lidar/range_max_m", "from": 5, "to": 40, "count": 4, "scale": "log"}]}})");
  ASSERT_EQ(s.points.size(), 4u);
  EXPECT_EQ(s.points.front().values[0].get<double>(), 5.0);
  EXPECT_EQ(s.points.back().values[0].get<double>(), 40.0);
  for (std::size_t i = 1; i < 4; ++i) {
    EXPECT_NEAR(s.points[i].values[0].get<double>() / s.points[i - 1].values[0].get<double>(), 2.0, 1e-12);
  }
}

TEST(Sweep, ALatinHypercubeUsesEveryStratumOfEveryAxisOnce) {
  const SweepConfig s = Read(R"({"sweep": {"design": "latin_hypercube", "points": 16, "design_seed": 7, "axes": [
      {"pointer": "/zones/ttc_threshold_s", "from": 2, "to": 6, "count": 2},
      {"pointer": "/perception/lidar/range_max_m", "from": 10, "to": 40, "count": 2, "scale": "log"}]}})");
  ASSERT_EQ(s.points.size(), 16u);
  std::set<int> tau_strata, range_strata;
  for (const SweepPoint& p : s.points) {
    EXPECT_TRUE(p.grid.empty());
    const double tau = p.values[0].get<double>(), range = p.values[1].get<double>();
    tau_strata.insert(static_cast<int>(std::floor((tau - 2.0) / 4.0 * 16)));
    range_strata.insert(static_cast<int>(std::floor(std::log(range / 10.0) / std::log(4.0) * 16)));
    EXPECT_DOUBLE_EQ(p.campaign.base.zones.ttc_threshold_s, tau);
  }
  EXPECT_EQ(tau_strata.size(), 16u);
  EXPECT_EQ(range_strata.size(), 16u);
  // A pure function of the design seed.
  const SweepConfig again = Read(R"({"sweep": {"design": "latin_hypercube", "points": 16, "design_seed": 7, "axes": [
      {"pointer": "/zones/ttc_threshold_s", "from": 2, "to": 6, "count": 2},
      {"pointer": "/perception/lidar/range_max_m", "from": 10, "to": 40, "count": 2, "scale": "log"}]}})");
  for (std::size_t i = 0; i < 16; ++i) EXPECT_EQ(again.points[i].values, s.points[i].values);
}

TEST(Sweep, BadAxesNameTheAxisTheValueAndTheRule) {
  const auto axes = [](const std::string& a) { return R"({"sweep": {"axes": [)" + a + "]}}"; };
  // An unknown pointer, with the key's real place suggested.
  std::string e = ErrorOf(axes(R"({"pointer": "/evaluation/ttc_threshold_s", "values": [2]})"));
  EXPECT_NE(e.find("sweep.json: /sweep/axes/0/pointer"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean \"/zones/ttc_threshold_s\""), std::string::npos) << e;
  // A value the key's rule forbids: the point, its values, the key and the rule.
  e = ErrorOf(
      axes(R"({"pointer": "/zones/gamma2_m", "values": [21.5]}, {"pointer": "/zones/ttc_threshold_s", "values": [4, -1]})"));
  EXPECT_NE(e.find("sweep.json: /sweep/axes/1: point 1 (/zones/gamma2_m = 21.5, /zones/ttc_threshold_s = -1)"), std::string::npos)
      << e;
  EXPECT_NE(e.find("/zones/ttc_threshold_s: must be > 0"), std::string::npos) << e;
  // A rule across keys names every axis's value.
  e = ErrorOf(axes(R"({"pointer": "/zones/gamma2_m", "values": [21.5, 5]})"));
  EXPECT_NE(e.find("point 1 (/zones/gamma2_m = 5)"), std::string::npos) << e;
  // An empty list, a fixed key, a section, a misspelt key, a range without its count.
  e = ErrorOf(axes(R"({"pointer": "/zones/gamma2_m", "values": []})"));
  EXPECT_NE(e.find("/sweep/axes/0/values = []: must be a non-empty array of values"), std::string::npos) << e;
  e = ErrorOf(axes(R"({"pointer": "/campaign/seed", "values": [1, 2]})"));
  EXPECT_NE(e.find("/sweep/axes/0/pointer = \"/campaign/seed\": must not be swept"), std::string::npos) << e;
  e = ErrorOf(axes(R"({"pointer": "/zones", "values": [1]})"));
  EXPECT_NE(e.find("names a section"), std::string::npos) << e;
  e = ErrorOf(axes(R"({"pointer": "/zones/gamma2_m", "valuse": [1]})"));
  EXPECT_NE(e.find("valuse"), std::string::npos) << e;
  EXPECT_NE(e.find("values"), std::string::npos) << e;
  e = ErrorOf(axes(R"({"pointer": "/zones/gamma2_m", "from": 15, "to": 25})"));
  EXPECT_NE(e.find("a range needs from, to and count"), std::string::npos) << e;
  e = ErrorOf(R"({"sweep": {"axes": []}})");
  EXPECT_NE(e.find("/sweep/axes = []: must be a non-empty array of axes"), std::string::npos) << e;
  e = ErrorOf(R"({"sweep": {"pareto": {"x": "collisions"}, "axes": [{"pointer": "/zones/gamma2_m", "values": [21.5]}]}})");
  EXPECT_NE(e.find("/sweep/pareto/x = \"collisions\": must be one of"), std::string::npos) << e;
}

TEST(Sweep, APointCampaignFileReadsBackToThePointsCampaign) {
  const SweepConfig s = Read(R"({"sweep": {"axes": [{"pointer": "/zones/ttc_threshold_s", "values": [3, 5]}]}})");
  for (std::size_t i = 0; i < s.points.size(); ++i) {
    EXPECT_EQ(CampaignFromJson(json(PointCampaignJson(s, i)), "point.json"), s.points[i].campaign);
  }
}

}  // namespace
}  // namespace saa::sampler
