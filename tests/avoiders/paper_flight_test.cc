// The paper's Section VI flight through the whole stack (docs/model.md, "Emergency evaluation" to "Avoiders").

#include <cmath>

#include <gtest/gtest.h>

#include "avoiders/avoider.h"
#include "engine/simulation.h"

namespace saa {
namespace {

engine::RunMetrics Fly(const std::string& avoider, engine::PerceptionMode mode, engine::Config c = {}) {
  c.perception.mode = mode;
  c.avoider.name = avoider;
  const auto a = avoiders::MakeAvoider(avoider, c);
  engine::Simulation sim(c, a.get());
  sim.Run();
  return sim.metrics();
}

double FirstThreatOn(const engine::RunMetrics& m, int object) {
  for (const engine::Event& e : m.events) {
    if (e.type == engine::EventType::kThreatOn && e.object == object) return e.t_s;
  }
  return NAN;
}

TEST(PaperFlight, GroundTruthFirstThreatAtPaperTimeAndGuidanceAvoidsBoth) {
  const engine::RunMetrics m = Fly("guidance", engine::PerceptionMode::kGroundTruth);
  EXPECT_NEAR(FirstThreatOn(m, 1), 3.112, 0.01);  // docs/model.md, "Emergency evaluation": TTC crosses 4 s at 3.112 s
  EXPECT_NEAR(m.avoidance.first_trigger_s, 3.112, 0.01);
  EXPECT_FALSE(m.collision());
  EXPECT_GT(m.objects[0].min_rd_m, 0.0);
  EXPECT_GT(m.objects[1].min_rd_m, 0.0);
  EXPECT_EQ(m.divergence, engine::Divergence::kNone);
}

TEST(PaperFlight, GroundTruthWithoutAvoiderCollides) {
  const engine::RunMetrics m = Fly("none", engine::PerceptionMode::kGroundTruth);
  EXPECT_NEAR(FirstThreatOn(m, 1), 3.112, 0.01);  // the evaluation still raises the alarm
  EXPECT_TRUE(m.collision());
  EXPECT_TRUE(m.objects[0].collided());
}

TEST(PaperFlight, LidarFirstThreatNearPaperTimeAndGuidanceAvoidsBoth) {
  const engine::RunMetrics m = Fly("guidance", engine::PerceptionMode::kLidar);
  EXPECT_NEAR(FirstThreatOn(m, 1), 3.112, 0.15);
  EXPECT_FALSE(m.collision());
  EXPECT_GT(m.objects[0].min_rd_m, 0.0);
  EXPECT_GT(m.objects[1].min_rd_m, 0.0);
}

TEST(PaperFlight, CalibratedWeightsLandNearThePaperTimeline) {
  // Default ζ/η = 6.25 (README: the fit). Measured: t4 14.165 s, t5 21.360 s (paper 14.020, 21.910).
  const engine::RunMetrics m = Fly("guidance", engine::PerceptionMode::kGroundTruth);
  double t4 = NAN, t5 = NAN;
  for (const engine::Event& e : m.events) {
    if (e.type != engine::EventType::kMode) continue;
    if (e.mode == engine::Mode::kCoast) t4 = e.t_s;
    if (e.mode == engine::Mode::kPilot) t5 = e.t_s;
  }
  EXPECT_NEAR(t4, 14.02, 0.5);
  EXPECT_NEAR(t5, 21.91, 1.0);
}

TEST(PaperFlight, AlertPersistenceRemovesTheModeChatter) {
  // Without persistence the first threat lapses at 3.735 s and returns at 5.750 s
  // (AVOID → COAST → AVOID); holding each threat for 3 s bridges that gap.
  const engine::RunMetrics plain = Fly("guidance", engine::PerceptionMode::kGroundTruth);
  engine::Config c;
  c.evaluation.alert_persistence_s = 3.0;
  const engine::RunMetrics held = Fly("guidance", engine::PerceptionMode::kGroundTruth, c);
  EXPECT_EQ(plain.avoidance.mode_changes, 5);
  EXPECT_EQ(held.avoidance.mode_changes, 3);  // AVOID, COAST, PILOT
  EXPECT_GT(held.avoidance.time_in_avoid_s, plain.avoidance.time_in_avoid_s);
  EXPECT_FALSE(held.collision());
}

TEST(PaperFlight, HandbackReturnsControlToThePilot) {
  // After the last object leaves D the mode is PILOT and the vehicle flies the pilot's (1, 0).
  engine::Config c;
  c.perception.mode = engine::PerceptionMode::kGroundTruth;
  c.avoider.name = "guidance";
  const auto a = avoiders::MakeAvoider("guidance", c);
  engine::Simulation sim(c, a.get());
  double handback = NAN;
  bool avoided = false;
  while (!sim.done()) {
    sim.Step();
    avoided |= sim.mode() == engine::Mode::kAvoid;
    if (std::isnan(handback) && avoided && sim.mode() == engine::Mode::kPilot) handback = sim.time_s();
    if (!std::isnan(handback) && sim.time_s() > handback + 0.01) {
      ASSERT_EQ(sim.mode(), engine::Mode::kPilot);
      EXPECT_EQ(sim.command().velocity_mps, Eigen::Vector2d(1.0, 0.0));
    }
  }
  ASSERT_FALSE(std::isnan(handback));
  EXPECT_LT(handback, 28.0);
  EXPECT_NEAR(sim.state()[engine::state::kVx], 1.0, 0.02);
  EXPECT_NEAR(sim.state()[engine::state::kVy], 0.0, 0.02);
}

TEST(PaperFlight, UnknownAvoiderAndBadSectionsAreConfigErrors) {
  engine::Config c;
  c.avoider.name = "guidnace";
  try {
    avoiders::ValidateAvoiderConfig(c, "x.json");
    FAIL();
  } catch (const engine::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/avoider/name = \"guidnace\": unknown avoider; valid: none, guidance"),
              std::string::npos)
        << e.what();
  }
  c.avoider.name = "guidance";
  c.avoider.sections = {{"guidance", {{"zeta_over_etta", 5}}}};
  try {
    avoiders::ValidateAvoiderConfig(c, "x.json");
    FAIL();
  } catch (const engine::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/avoider/guidance/zeta_over_etta: unknown key; did you mean \"zeta_over_eta\""),
              std::string::npos)
        << e.what();
  }
  c.avoider.sections = {{"guidence", nlohmann::json::object()}};
  EXPECT_THROW(avoiders::ValidateAvoiderConfig(c, "x.json"), engine::ConfigError);
}

}  // namespace
}  // namespace saa
