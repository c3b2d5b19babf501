#include "sampler/sampler.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "engine/simulation.h"

namespace saa::sampler {
namespace {

TEST(Sampler, EncounterDependsOnlyOnSeedAndIndex) {
  const CampaignConfig c;
  EXPECT_EQ(SampleEncounter(c, 17), SampleEncounter(c, 17));
  EXPECT_NE(SampleEncounter(c, 17).scenario, SampleEncounter(c, 18).scenario);
  CampaignConfig other = c;
  other.seed = 2;
  EXPECT_NE(SampleEncounter(other, 17).scenario, SampleEncounter(c, 17).scenario);
  // A campaign of a different size or start draws the same encounter 17.
  CampaignConfig bigger = c;
  bigger.encounters = 50000;
  bigger.first = 10;
  EXPECT_EQ(SampleEncounter(bigger, 17), SampleEncounter(c, 17));
  const engine::Config e = SampleEncounter(c, 17);
  EXPECT_EQ(e.sim.seed, c.seed);
  EXPECT_EQ(e.sim.encounter, 17u);
}

TEST(Sampler, IntendedClosestApproachIsRealisedInTheGroundTruth) {
  // Straight-line flight (constant pilot, no static obstacles, no avoidance): each moving
  // object's closest approach to the simulated UAV happens when and where the sampler intended.
  CampaignConfig c;
  c.distribution.pilot = {1.0, 0.0, 0.0};
  c.distribution.static_obstacles = {0, 0};
  c.distribution.maneuvering_share = 0.0;  // a manoeuvring object's CPA is only nominal
  c.base.perception.mode = engine::PerceptionMode::kGroundTruth;
  int checked = 0;
  for (std::uint64_t k = 0; k < 20; ++k) {
    const engine::Config e = SampleEncounter(c, k);
    const std::vector<IntendedCpa> intended = IntendedGeometry(c, k);
    ASSERT_EQ(intended.size(), e.scenario.objects.size());
    engine::Simulation sim(e);
    std::vector<double> best(intended.size(), 1e9), when(intended.size(), 0.0);
    while (!sim.done()) {
      sim.Step();
      const Eigen::Vector2d p = sim.state().head<2>();
      for (std::size_t i = 0; i < intended.size(); ++i) {
        const double d = (sim.objects()[i].center_m - p).norm();
        if (d < best[i]) best[i] = d, when[i] = sim.time_s();
      }
    }
    for (std::size_t i = 0; i < intended.size(); ++i) {
      if (intended[i].time_s > e.scenario.duration_s - 1.0 || intended[i].miss_m < 0.5) continue;  // see below
      EXPECT_NEAR(best[i], intended[i].miss_m, 0.02) << "encounter " << k << " object " << i;
      EXPECT_NEAR(when[i], intended[i].time_s, 0.05) << "encounter " << k << " object " << i;
      ++checked;
    }
  }
  // Near-zero misses are skipped: there the minimum distance's time is ill-conditioned.
  EXPECT_GT(checked, 15);
}

TEST(Sampler, PilotModelsAndStaticObstaclesFollowTheDistribution) {
  CampaignConfig c;
  c.distribution.static_obstacles = {2, 2};
  int careless = 0, changes = 0, constant = 0, moving = 0, manoeuvring = 0;
  for (std::uint64_t k = 0; k < 300; ++k) {
    const engine::Config e = SampleEncounter(c, k);
    int statics = 0;
    for (const engine::ObjectConfig& o : e.scenario.objects) {
      if (o.velocity_mps.norm() > 0) {
        ++moving;
        manoeuvring += o.turn_rate_deg_s != 0.0 && o.acceleration_mps2 != 0.0;
        continue;
      }
      ++statics;
      EXPECT_GE(o.position_m.norm(), c.distribution.clear_start_m);  // the start area is clear
      EXPECT_LE(std::abs(o.position_m.y()), c.distribution.static_corridor_half_width_m + 1e-12);
    }
    EXPECT_EQ(statics, 2);
    if (e.scenario.pilot.model == engine::PilotModel::kSchedule) {
      ++changes;
    } else if (std::abs(std::atan2(e.scenario.pilot.velocity_mps.y(), e.scenario.pilot.velocity_mps.x())) > 1e-12) {
      ++careless;  // aimed off north: at the first static obstacle
      const Eigen::Vector2d target = e.scenario.objects.front().position_m;
      EXPECT_NEAR(e.scenario.pilot.velocity_mps.normalized().dot(target.normalized()), 1.0, 1e-12);
    } else {
      ++constant;
    }
  }
  EXPECT_NEAR(static_cast<double>(manoeuvring) / moving, c.distribution.maneuvering_share, 0.06);
  // Weights 0.5 / 0.3 / 0.2 over 300 draws (±4σ).
  EXPECT_NEAR(constant / 300.0, 0.5, 0.12);
  EXPECT_NEAR(changes / 300.0, 0.3, 0.11);
  EXPECT_NEAR(careless / 300.0, 0.2, 0.10);
}

TEST(Sampler, CampaignConfigRoundTripsAndRejectsBadRanges) {
  CampaignConfig c;
  c.encounters = 77;
  c.avoiders = {"guidance"};
  c.distribution.miss_distance_m = {0.5, 1.0};
  const nlohmann::json j = nlohmann::json::parse(CampaignToJson(c).dump());
  EXPECT_EQ(CampaignFromJson(j, "x.json"), c);
  const auto error = [](const nlohmann::json& bad) {
    try {
      CampaignFromJson(bad, "x.json");
    } catch (const engine::ConfigError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error({{"campaign", {{"distribution", {{"radius_m", {2, 1}}}}}}}),
            "x.json: /campaign/distribution/radius_m = [2,1]: must have lo <= hi");
  EXPECT_NE(error({{"campaign", {{"encounter", 5}}}}).find("/campaign/encounter: unknown key; did you mean \"encounters\"?"),
            std::string::npos);
  EXPECT_NE(error({{"campaign", {{"distribution", {{"moving_objects", {1.5, 2}}}}}}}).find("must be whole numbers"),
            std::string::npos);
  EXPECT_NE(error({{"zones", {{"gamma3_m", 1}}}}).find("/zones/gamma3_m"), std::string::npos);  // base config checked too
}

TEST(Sampler, ShippedCampaignConfigsLoadAndTheDefaultMatches) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(SAA_SOURCE_DIR "/configs")) {
    if (entry.path().extension() != ".json") continue;
    std::ifstream f(entry.path());
    if (!nlohmann::json::parse(f).contains("campaign")) continue;
    EXPECT_NO_THROW(LoadCampaign(entry.path().string())) << entry.path();
    ++n;
  }
  EXPECT_GE(n, 1);
  EXPECT_EQ(LoadCampaign(SAA_SOURCE_DIR "/configs/campaign_default.json"), DefaultCampaign());
}

// The stress model's encounters, pinned: a fingerprint of the first 3000 encounters of the
// default campaign (and of a variant with every pilot turning), taken before the encounter
// model became a parameter vector. A change that moves any draw changes every campaign result.
// The labels (what each object and the pilot are), which came later and change no flight, are
// left out.
std::string Fingerprint(const CampaignConfig& c, std::uint64_t n) {
  std::uint64_t h = 1469598103934665603ULL;
  for (std::uint64_t k = 0; k < n; ++k) {
    nlohmann::ordered_json j = engine::ConfigToJson(SampleEncounter(c, k));
    j["scenario"]["pilot"].erase("label");
    for (auto& object : j["scenario"]["objects"]) object.erase("label");
    for (unsigned char ch : j.dump()) h = (h ^ ch) * 1099511628211ULL;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

// Every sampled object and pilot says what it is, as the record of its run will: the class
// that set its speed, "static" or "moving", and the pilot model drawn.
TEST(Sampler, SampledObjectsAndPilotsCarryTheirLabels) {
  CampaignConfig c;
  std::map<std::string, int> pilots;
  for (std::uint64_t k = 0; k < 300; ++k) {
    const engine::Config e = SampleEncounter(c, k);
    ++pilots[e.scenario.pilot.label];
    for (const engine::ObjectConfig& o : e.scenario.objects) {
      EXPECT_EQ(o.label, o.velocity_mps.isZero() ? "static" : "moving") << k;
    }
    if (e.scenario.pilot.label == "heading_changes") {
      EXPECT_EQ(e.scenario.pilot.model, engine::PilotModel::kSchedule) << k;
    }
  }
  EXPECT_GT(pilots["constant"], 0);
  EXPECT_GT(pilots["heading_changes"], 0);
  EXPECT_GT(pilots["careless"], 0);
  EXPECT_EQ(pilots.size(), 3u);
  c = LoadCampaign(SAA_SOURCE_DIR "/configs/campaign_nominal.json");
  std::map<std::string, int> classes;
  for (std::uint64_t k = 0; k < 300; ++k) {
    for (const engine::ObjectConfig& o : SampleEncounter(c, k).scenario.objects) ++classes[o.label];
  }
  for (const char* name : {"pedestrian", "cyclist", "drone", "car", "static"}) EXPECT_GT(classes[name], 0) << name;
  EXPECT_EQ(classes.size(), 5u);
}

TEST(Sampler, StressModelEncountersAreUnchanged) {
  CampaignConfig c;
  EXPECT_EQ(Fingerprint(c, 3000), "1dec420f0685d75a");
  c.distribution.pilot = {0.0, 1.0, 0.0};
  c.distribution.heading_change_interval_s = {1.0, 3.0};
  c.distribution.maneuvering_share = 0.7;
  c.distribution.lidar_noise_scale = {0.5, 2.0};
  c.seed = 99;
  EXPECT_EQ(Fingerprint(c, 1000), "300e7acf6c49db38");
}

}  // namespace
}  // namespace saa::sampler
