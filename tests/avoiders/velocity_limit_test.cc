#include "avoiders/velocity_limit.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "engine/lidar.h"
#include "engine/simulation.h"

namespace saa::avoiders {
namespace {

TEST(VelocityLimit, AllowedSpeedStopsExactlyAtTheMargin) {
  VelocityLimitConfig c;
  c.position_gain = 1e9;  // braking branch only
  const VelocityLimitAvoider a(c);
  EXPECT_EQ(a.AllowedSpeed(c.margin_m), 0.0);
  EXPECT_EQ(a.AllowedSpeed(0.5 * c.margin_m), 0.0);
  double previous = 0.0;
  for (double d : {3.5, 4.0, 6.0, 10.0, 20.0}) {
    const double v = a.AllowedSpeed(d);
    // Reaction delay, then constant braking: the distance covered is exactly what is left.
    EXPECT_NEAR(v * c.delay_s + v * v / (2 * c.brake_decel_mps2), d - c.margin_m, 1e-12) << d;
    EXPECT_GT(v, previous);
    previous = v;
  }
  VelocityLimitConfig p;  // near the margin the proportional limit takes over
  const VelocityLimitAvoider b(p);
  EXPECT_NEAR(b.AllowedSpeed(p.margin_m + 0.1), p.position_gain * 0.1, 1e-12);
}

// One LIDAR scan from a level UAV at the origin, heading north, of the given objects.
engine::LidarScan ScanOf(std::vector<engine::ObjectState> objects, const engine::LidarConfig& lc = {}) {
  const engine::Lidar lidar(lc);
  engine::LidarScan scan = lidar.MakeScan();
  engine::StateVector x = engine::StateVector::Zero();
  x[engine::state::kZ] = -2.0;
  lidar.Scan(x, objects, 0, nullptr, scan);
  return scan;
}

AvoiderInput Input(const engine::LidarScan& scan, Eigen::Vector2d pilot) {
  AvoiderInput in;
  in.pilot_velocity_mps = pilot;
  in.r_max_mps = 5.0;
  in.scan = &scan;
  return in;
}

TEST(VelocityLimit, SlideKeepsTheTangentialComponentAndStopScalesTheWhole) {
  // A thin pole 4 m due north: every return falls in the bin centred on north.
  const engine::LidarScan scan = ScanOf({{{4.05, 0.0}, {0, 0}, 0.05}});
  VelocityLimitConfig c;
  c.guide_angle_deg = 0.0;
  c.behavior = VelocityLimitConfig::Behavior::kSlide;
  VelocityLimitAvoider slide(c);
  const Eigen::Vector2d pilot(1.0, 1.0);
  const Eigen::Vector2d v = slide.Command(Input(scan, pilot)).velocity_mps;
  const double allowed = slide.AllowedSpeed(4.0);
  ASSERT_LT(allowed, 1.0);
  EXPECT_NEAR(v.x(), allowed, 1e-9);  // towards the pole: cut to what can still stop
  EXPECT_EQ(v.y(), 1.0);              // along it: untouched
  c.behavior = VelocityLimitConfig::Behavior::kStop;
  VelocityLimitAvoider stop(c);
  const Eigen::Vector2d w = stop.Command(Input(scan, pilot)).velocity_mps;
  EXPECT_NEAR(w.x(), allowed, 1e-9);  // the same component towards the pole ...
  EXPECT_NEAR(w.y(), w.x(), 1e-12);   // ... but the command keeps its direction
  // Flying away from the pole is not limited at all.
  EXPECT_EQ(stop.Command(Input(scan, {-0.3, 1.0})).velocity_mps, Eigen::Vector2d(-0.3, 1.0));
}

TEST(VelocityLimit, BlindSectorBlocksUnlessAllowed) {
  const engine::LidarScan scan = ScanOf({});
  VelocityLimitConfig c;
  c.guide_angle_deg = 0.0;
  VelocityLimitAvoider strict(c);
  EXPECT_EQ(strict.Command(Input(scan, {-1.0, 0.0})).velocity_mps, Eigen::Vector2d::Zero());  // backwards: no data
  EXPECT_EQ(strict.Command(Input(scan, {1.0, 0.0})).velocity_mps, Eigen::Vector2d(1.0, 0.0));
  const auto& bins = strict.bins();
  EXPECT_TRUE(std::isnan(bins[bins.size() / 2]));   // 180°: behind
  EXPECT_EQ(bins[0], scan.range_max_m);             // ahead: free to the sensor's range
  c.move_without_data = true;
  VelocityLimitAvoider lax(c);
  EXPECT_EQ(lax.Command(Input(scan, {-1.0, 0.0})).velocity_mps, Eigen::Vector2d(-1.0, 0.0));
}

TEST(VelocityLimit, StopsWithTheConfiguredMarginBeforeAStaticObstacle) {
  // The pilot flies at 1.5 m/s straight at a 1 m pillar and keeps pushing; LIDAR perception.
  for (double margin : {2.0, 3.0}) {
    engine::Config c;
    c.scenario.duration_s = 30.0;
    c.scenario.pilot.velocity_mps = {1.5, 0.0};
    c.scenario.objects = {{{25.0, 0.0}, {0.0, 0.0}, 1.0}};
    c.avoider.name = "velocity_limit";
    c.avoider.sections["velocity_limit"] = {{"behavior", "stop"}, {"margin_m", margin}};
    const auto a = MakeAvoider("velocity_limit", c);
    engine::Simulation sim(c, a.get());
    double closest = std::numeric_limits<double>::infinity();
    while (!sim.done()) {
      sim.Step();
      closest = std::min(closest, sim.rd_m(0) + c.zones.gamma4_m);  // centre to surface
    }
    const double final_gap = sim.rd_m(0) + c.zones.gamma4_m;
    EXPECT_FALSE(sim.metrics().collision());
    EXPECT_NEAR(final_gap, margin, 0.15) << margin;  // held at the margin ...
    EXPECT_GT(closest, margin - 0.15) << margin;     // ... without overshooting into it
    EXPECT_LT(std::hypot(sim.state()[engine::state::kVx], sim.state()[engine::state::kVy]), 0.05);
  }
}

TEST(VelocityLimit, SlideSkirtsAnObstacleThePilotFliesObliquelyInto) {
  // Pilot: north-east at 1.4 m/s into a large static cylinder ahead and to the left of the
  // track; slide keeps moving east along it, stop halts.
  engine::Config c;
  c.scenario.duration_s = 25.0;
  c.scenario.pilot.velocity_mps = {1.0, 1.0};
  c.scenario.objects = {{{14.0, 6.0}, {0.0, 0.0}, 4.0}};
  auto fly = [&](const char* behavior) {
    engine::Config v = c;
    v.avoider.name = "velocity_limit";
    v.avoider.sections["velocity_limit"] = {{"behavior", behavior}};
    const auto a = MakeAvoider("velocity_limit", v);
    engine::Simulation sim(v, a.get());
    sim.Run();
    EXPECT_FALSE(sim.metrics().collision()) << behavior;
    return Eigen::Vector2d(sim.state()[engine::state::kX], sim.state()[engine::state::kY]);
  };
  const Eigen::Vector2d slid = fly("slide"), stopped = fly("stop");
  EXPECT_GT(slid.y(), stopped.y() + 3.0);  // metres further along the obstacle
}

}  // namespace
}  // namespace saa::avoiders
