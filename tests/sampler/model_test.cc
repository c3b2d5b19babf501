#include "sampler/model.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

#include <gtest/gtest.h>

#include "engine/config.h"
#include "sampler/sampler.h"

namespace saa::sampler {
namespace {

// A model with every kind of component: truncated normal and lognormal, weighted counts, classes.
CampaignConfig Mixed() {
  CampaignConfig c;
  EncounterDistribution& d = c.distribution;
  d.uav_speed_mps = {0.5, 2.5, Dist::Kind::kNormal, 1.2, 0.3};
  d.moving_objects = {0, 3, {0.1, 0.4, 0.3, 0.2}};
  d.time_to_cpa_s = {0.0, 30.0};
  d.miss_distance_m = {0.0, 40.0, Dist::Kind::kLognormal, 8.0, 1.0};
  d.object_classes = {{"pedestrian", 0.6, {0.5, 2.5, Dist::Kind::kNormal, 1.4, 0.3}, {0.3, 0.3}},
                      {"drone", 0.4, {1.0, 8.0, Dist::Kind::kLognormal, 4.0, 0.4}, {0.2, 0.6}}};
  d.static_obstacles = {0, 2, {0.5, 0.3, 0.2}};
  d.pilot = {0.6, 0.3, 0.1};
  d.lidar_noise_scale = {0.8, 1.5};
  return c;
}

TEST(Model, AnEncounterIsADeterministicFunctionOfItsParameters) {
  for (const CampaignConfig& c : {CampaignConfig{}, Mixed()}) {
    const Layout layout = ModelLayout(c.distribution);
    for (std::uint64_t k = 0; k < 300; ++k) {
      const Encounter drawn = DrawEncounter(c, k);
      ASSERT_EQ(drawn.x.values.size(), layout.components.size());
      EXPECT_EQ(drawn.config, SampleEncounter(c, k));
      const Encounter rebuilt = EncounterFromValues(c, k, drawn.x.values);
      ASSERT_EQ(rebuilt.config, drawn.config) << "encounter " << k;
      EXPECT_EQ(rebuilt.x.log_p, drawn.x.log_p);
      EXPECT_EQ(rebuilt.x.active, drawn.x.active);
      EXPECT_TRUE(std::isfinite(drawn.x.log_p));
      // Through JSON, as saa sample prints x and a campaign file takes it back.
      const std::vector<double> parsed =
          ParametersFromJson(layout, nlohmann::json::parse(ParametersToJson(layout, drawn.x).dump()), "t", "/x");
      EXPECT_EQ(parsed, drawn.x.values);
    }
  }
}

TEST(Model, LogDensityIsTheSumOverTheComponentsTheEncounterUsed) {
  // The default model is uniform throughout: find an encounter with no static obstacle, one
  // threatening non-manoeuvring object and a constant pilot, and compute log p by hand.
  const CampaignConfig c;
  const double expected = -std::log(0.5)       // uav speed U(1, 1.5)
                          + std::log(1.0 / 3)  // 0 static obstacles of 0–2
                          + std::log(0.5)      // constant pilot
                          + std::log(1.0 / 3)  // 1 moving object of 1–3
                          + std::log(0.8)      // threatening
                          - std::log(8.0)      // time to CPA U(6, 14)
                          - std::log(3.0)      // miss U(0, 3)
                          + std::log(0.5)      // side
                          - std::log(300.0)    // bearing U(−150, 150)
                          - std::log(3.0)      // speed U(0.5, 3.5)
                          - std::log(1.7)      // radius U(0.3, 2)
                          + std::log(0.8);     // not manoeuvring; LIDAR noise is fixed: no term
  const Layout layout = ModelLayout(c.distribution);
  int found = 0;
  for (std::uint64_t k = 0; k < 2000 && found < 3; ++k) {
    const Encounter e = DrawEncounter(c, k);
    const auto value = [&](const char* name) { return e.x.values[static_cast<std::size_t>(layout.Index(name))]; };
    if (value("static_obstacles") != 0 || value("moving_objects") != 0 || value("pilot.model") != 0 ||
        value("moving[0].threatening") != 1 || value("moving[0].maneuvering") != 1) {
      continue;
    }
    ++found;
    EXPECT_NEAR(e.x.log_p, expected, 1e-12) << "encounter " << k;
    const int used = static_cast<int>(std::count(e.x.active.begin(), e.x.active.end(), 1));
    EXPECT_EQ(used, 13);  // the 12 terms above and the fixed noise scale
  }
  EXPECT_EQ(found, 3);
}

TEST(Model, LogDensityIsFiniteExactlyOnTheSupport) {
  const CampaignConfig c = Mixed();
  const Layout layout = ModelLayout(c.distribution);
  const Encounter e = DrawEncounter(c, 5);
  for (const char* name : {"uav_speed_mps", "moving[0].speed_mps", "static[0].along_m", "moving[1].miss_distance_m"}) {
    std::vector<double> x = e.x.values;
    const std::size_t i = static_cast<std::size_t>(layout.Index(name));
    x[i] = 1e6;
    EXPECT_THROW(EncounterFromValues(c, 5, x), engine::ConfigError) << name;
    x[i] = -1e6;
    EXPECT_THROW(EncounterFromValues(c, 5, x), engine::ConfigError) << name;
  }
  // Every category of a discrete component with p > 0 is accepted; one past them is not.
  std::vector<double> x = e.x.values;
  const std::size_t count = static_cast<std::size_t>(layout.Index("moving_objects"));
  for (double v : {0.0, 1.0, 2.0, 3.0}) {
    x[count] = v;
    EXPECT_TRUE(std::isfinite(EncounterFromValues(c, 5, x).x.log_p));
  }
  x[count] = 4.0;
  EXPECT_THROW(EncounterFromValues(c, 5, x), engine::ConfigError);
}

TEST(Model, TruncatedDistributionsAreConsistent) {
  for (const Dist& d : {Dist{0.0, 40.0, Dist::Kind::kLognormal, 8.0, 1.0}, Dist{0.5, 2.5, Dist::Kind::kNormal, 1.2, 0.3},
                        Dist{-3.0, 10.0, Dist::Kind::kNormal, 12.0, 2.0}, Dist{2.0, 5.0}}) {
    // The density integrates to 1 over the support (Simpson, 20 000 panels) …
    const int n = 20000;
    const double h = (d.hi - d.lo) / n;
    double integral = 0.0;
    for (int i = 0; i <= n; ++i) {
      const double x = d.lo + h * i;
      const double f = x <= 0.0 && d.kind == Dist::Kind::kLognormal ? 0.0 : std::exp(d.LogPdf(x));
      integral += f * (i == 0 || i == n ? 1.0 : i % 2 ? 4.0 : 2.0);
    }
    EXPECT_NEAR(integral * h / 3.0, 1.0, 2e-6);
    // … and the quantile inverts the CDF.
    for (double u : {1e-9, 0.01, 0.3, 0.5, 0.77, 0.999}) EXPECT_NEAR(d.Cdf(d.Quantile(u)), u, 1e-9);
    EXPECT_EQ(d.LogPdf(d.lo - 1e-9), -std::numeric_limits<double>::infinity());
  }
}

// Kolmogorov–Smirnov distance between draws and a CDF.
double KsDistance(std::vector<double> x, const Dist& d) {
  std::sort(x.begin(), x.end());
  double worst = 0.0;
  const double n = static_cast<double>(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double f = d.Cdf(x[i]);
    worst = std::max({worst, std::abs(f - static_cast<double>(i) / n), std::abs(static_cast<double>(i + 1) / n - f)});
  }
  return worst;
}

TEST(Model, SampledParametersFollowTheirDistributions) {
  // Goodness of fit per component, used and unused draws alike: KS for continuous components
  // with an unconditional distribution, chi-square for discrete ones (both at the 0.1 % level).
  const CampaignConfig c = Mixed();
  const Layout layout = ModelLayout(c.distribution);
  const int n = 4000;
  std::vector<std::vector<double>> draws(layout.components.size());
  for (std::uint64_t k = 0; k < n; ++k) {
    const Encounter e = DrawEncounter(c, k);
    for (std::size_t i = 0; i < draws.size(); ++i) draws[i].push_back(e.x.values[i]);
  }
  const EncounterDistribution& d = c.distribution;
  const std::map<std::string, Dist> continuous = {{"uav_speed_mps", d.uav_speed_mps},
                                                  {"moving[0].time_to_cpa_s", d.time_to_cpa_s},
                                                  {"moving[2].miss_distance_m", d.miss_distance_m},
                                                  {"moving[1].approach_bearing_deg", d.approach_bearing_deg},
                                                  {"static[1].radius_m", d.static_radius_m},
                                                  {"pilot.turn[3]_deg", d.heading_change_deg},
                                                  {"pilot.interval[0]_s", d.heading_change_interval_s},
                                                  {"lidar_noise_scale", d.lidar_noise_scale}};
  for (const auto& [name, dist] : continuous) {
    EXPECT_LT(KsDistance(draws[static_cast<std::size_t>(layout.Index(name))], dist), 1.95 / std::sqrt(n)) << name;
  }
  int discrete = 0;
  for (int i : layout.discrete) {
    const Component& comp = layout.components[static_cast<std::size_t>(i)];
    std::vector<double> observed(comp.prior.size(), 0.0);
    for (double v : draws[static_cast<std::size_t>(i)]) observed[static_cast<std::size_t>(v)] += 1.0;
    double chi2 = 0.0;
    int dof = -1;
    for (std::size_t j = 0; j < observed.size(); ++j) {
      if (comp.prior[j] == 0.0) continue;
      const double expected = n * comp.prior[j];
      chi2 += (observed[j] - expected) * (observed[j] - expected) / expected;
      ++dof;
    }
    // 0.1 % critical values of chi-square for 1 … 3 degrees of freedom.
    const double critical[] = {0.0, 10.83, 13.82, 16.27};
    EXPECT_LT(chi2, critical[dof]) << comp.name;
    ++discrete;
  }
  EXPECT_GT(discrete, 10);
}

TEST(Model, ACampaignGivenXBuildsThatEncounterForEveryIndex) {
  const CampaignConfig c = Mixed();
  const Encounter e = DrawEncounter(c, 42);
  nlohmann::json file = nlohmann::json::parse(CampaignToJson(c).dump());
  file["campaign"]["x"] = nlohmann::json::parse(ParametersToJson(ModelLayout(c.distribution), e.x).dump());
  const CampaignConfig given = CampaignFromJson(file, "given.json");
  engine::Config replayed = SampleEncounter(given, 42);
  EXPECT_EQ(replayed, e.config);
  // Another index: the same geometry, the noise of that index.
  replayed = SampleEncounter(given, 7);
  EXPECT_EQ(replayed.scenario, e.config.scenario);
  EXPECT_EQ(replayed.sim.encounter, 7u);
  // And the file round-trips.
  EXPECT_EQ(CampaignFromJson(nlohmann::json::parse(CampaignToJson(given).dump()), "again.json"), given);

  nlohmann::json missing = file;
  missing["campaign"]["x"].erase("uav_speed_mps");
  try {
    CampaignFromJson(missing, "missing.json");
    ADD_FAILURE() << "a missing component was accepted";
  } catch (const engine::ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("/campaign/x/uav_speed_mps"), std::string::npos) << err.what();
  }
  nlohmann::json misspelt = file;
  misspelt["campaign"]["x"]["uav_sped_mps"] = 1.0;
  try {
    CampaignFromJson(misspelt, "misspelt.json");
    ADD_FAILURE() << "an unknown component was accepted";
  } catch (const engine::ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("did you mean \"uav_speed_mps\""), std::string::npos) << err.what();
  }
  nlohmann::json outside = file;
  outside["campaign"]["x"]["uav_speed_mps"] = 9.0;
  try {
    CampaignFromJson(outside, "outside.json");
    ADD_FAILURE() << "a value outside the support was accepted";
  } catch (const engine::ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("[0.5, 2.5]"), std::string::npos) << err.what();
  }
}

TEST(Model, AScenarioFamilyVariesOnlyItsObjectsVelocities) {
  CampaignConfig c;
  c.base.scenario.objects = {{{30.0, -10.0}, {-3.0, 1.0}, 1.0}, {{30.0, 30.0}, {-2.0, -1.0}, 2.0}};
  c.distribution.family = {{1, {0.5, 4.0}, {-180.0, 180.0}}};
  const Layout layout = ModelLayout(c.distribution);
  ASSERT_EQ(layout.components.size(), 2u);
  EXPECT_EQ(layout.components[0].name, "objects[1].speed_mps");
  for (std::uint64_t k = 0; k < 50; ++k) {
    const Encounter e = DrawEncounter(c, k);
    const double speed = e.x.values[0], heading = e.x.values[1] * std::numbers::pi / 180.0;
    EXPECT_EQ(e.config.scenario.objects[0], c.base.scenario.objects[0]);
    EXPECT_NEAR(e.config.scenario.objects[1].velocity_mps.x(), speed * std::cos(heading), 1e-12);
    EXPECT_NEAR(e.config.scenario.objects[1].velocity_mps.y(), speed * std::sin(heading), 1e-12);
    EXPECT_NEAR(e.x.log_p, -std::log(3.5) - std::log(360.0), 1e-12);
    EXPECT_EQ(EncounterFromValues(c, k, e.x.values).config, e.config);
  }
  // The frame is NED, so a heading of 90° is east (+y): clockwise from north, seen from above,
  // as the config reference says.
  CampaignConfig east = c;
  east.distribution.family = {{1, {2.0, 2.0}, {90.0, 90.0}}};
  const Eigen::Vector2d v = DrawEncounter(east, 0).config.scenario.objects[1].velocity_mps;
  EXPECT_NEAR(v.x(), 0.0, 1e-12);
  EXPECT_NEAR(v.y(), 2.0, 1e-12);
  // An object the base scenario does not have is a config error naming it.
  nlohmann::json file = nlohmann::json::parse(CampaignToJson(c).dump());
  file["campaign"]["distribution"]["family"][0]["object"] = 2;
  try {
    CampaignFromJson(file, "family.json");
    ADD_FAILURE() << "object 2 of 2 accepted";
  } catch (const engine::ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("/campaign/distribution/family/0/object"), std::string::npos) << err.what();
  }
}

TEST(Model, StandardCoordinatesMapThroughTheQuantiles) {
  // At z = 0 every continuous component sits at its (truncated) median; the discrete ones as given.
  const CampaignConfig c = Mixed();
  const Layout layout = ModelLayout(c.distribution);
  StandardPoint s{std::vector<double>(layout.continuous.size(), 0.0), std::vector<int>(layout.discrete.size(), 0)};
  s.d[static_cast<std::size_t>(std::find(layout.discrete.begin(), layout.discrete.end(), layout.Index("moving_objects")) -
                               layout.discrete.begin())] = 2;
  const Encounter e = EncounterAt(c, 3, s);
  EXPECT_EQ(e.config.scenario.objects.size(), 2u);
  EXPECT_EQ(e.x.values[static_cast<std::size_t>(layout.Index("uav_speed_mps"))], c.distribution.uav_speed_mps.Quantile(0.5));
  EXPECT_EQ(e.x.values[static_cast<std::size_t>(layout.Index("moving[0].miss_distance_m"))],
            c.distribution.miss_distance_m.Quantile(0.5));
  EXPECT_EQ(e.x.values[static_cast<std::size_t>(layout.Index("moving[1].speed_mps"))],
            c.distribution.object_classes[0].speed_mps.Quantile(0.5));
  EXPECT_EQ(EncounterFromValues(c, 3, e.x.values).config, e.config);
}

}  // namespace
}  // namespace saa::sampler
