// Encounters every avoider is expected to resolve, and the ones a baseline fails by design.

#include <gtest/gtest.h>

#include "avoiders/avoider.h"
#include "avoiders/conformance.h"
#include "engine/simulation.h"

namespace saa::avoiders {
namespace {

struct Flown {
  bool collided;
  double min_rd_m;
  engine::RunMetrics metrics;
};

Flown Fly(engine::Config c, const std::string& avoider) {
  c.avoider.name = avoider;
  const auto a = MakeAvoider(avoider, c);
  engine::Simulation sim(c, a.get());
  sim.Run();
  return {sim.metrics().collision(), sim.metrics().min_rd_m, sim.metrics()};
}

class HeadOnResolved : public ::testing::TestWithParam<std::string> {};

TEST_P(HeadOnResolved, SingleHeadOnObjectIsMissed) {
  for (double offset : {0.0, 0.3, -1.0}) {
    const Flown alone = Fly(HeadOnScenario(offset), "none");
    ASSERT_TRUE(alone.collided) << offset;  // the pilot alone would hit it
    const Flown f = Fly(HeadOnScenario(offset), GetParam());
    EXPECT_FALSE(f.collided) << GetParam() << " offset " << offset;
    EXPECT_GT(f.min_rd_m, 0.1) << GetParam() << " offset " << offset;
    EXPECT_EQ(f.metrics.divergence, engine::Divergence::kNone);
  }
}

INSTANTIATE_TEST_SUITE_P(Avoiders, HeadOnResolved, ::testing::Values("guidance", "mpc", "field", "vo"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

class PaperScenarioResolved : public ::testing::TestWithParam<std::string> {};

TEST_P(PaperScenarioResolved, GroundTruthPerception) {
  const engine::Config c = PaperScenario();  // ground truth, evaluated at 40 Hz
  ASSERT_TRUE(Fly(c, "none").collided);
  const Flown f = Fly(c, GetParam());
  EXPECT_FALSE(f.collided) << GetParam();
  EXPECT_GT(f.min_rd_m, 0.1) << GetParam();
  EXPECT_EQ(f.metrics.avoidance.solver_fallbacks, 0) << GetParam();
}

INSTANTIATE_TEST_SUITE_P(Avoiders, PaperScenarioResolved, ::testing::Values("guidance", "mpc"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

// velocity_limit reads only range returns and limits only the UAV's own motion towards them. An
// object overtaking from behind is in the LIDAR's blind zone, and even a 360° sensor would not
// help: the pilot flies away from it, so there is nothing to limit. Pinned down here (and in the
// README): the UAV is hit, while guidance, which knows the track's velocity, is not.
TEST(VelocityLimitByDesign, IsHitByAnObjectFromBehind) {
  engine::Config c;
  c.perception.mode = engine::PerceptionMode::kGroundTruth;
  c.scenario.duration_s = 20.0;
  c.scenario.pilot.velocity_mps = {1.0, 0.0};
  c.scenario.objects = {{{-15.0, 0.2}, {3.0, 0.0}, 0.5}};
  for (const char* behavior : {"stop", "slide"}) {
    for (double fov : {270.0, 360.0}) {
      engine::Config v = c;
      v.perception.lidar.fov_deg = fov;
      v.avoider.sections["velocity_limit"] = {{"behavior", behavior}};
      const Flown f = Fly(v, "velocity_limit");
      EXPECT_TRUE(f.collided) << behavior << " fov " << fov;
      EXPECT_GT(f.metrics.avoidance.solves, 0) << "it was asked to avoid";
    }
  }
  EXPECT_FALSE(Fly(c, "guidance").collided);
}

}  // namespace
}  // namespace saa::avoiders
