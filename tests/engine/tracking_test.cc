// Tracking through the whole perception chain (scans with default noise → detections → tracks),
// flown in the simulation with ground truth to compare against.

#include <cmath>

#include <gtest/gtest.h>

#include "engine/simulation.h"
#include "testing/flight.h"

namespace saa::engine {
namespace {

// A hovering UAV facing north, with the given objects.
Config Hovering(std::vector<ObjectConfig> objects, double duration_s) {
  Config c = saa::testing::OpenSky({0, 0}, {0, 0}, duration_s);
  c.scenario.objects = std::move(objects);
  return c;
}

TEST(Tracking, CrossingObjectVelocityAndPositionConverge) {
  // 3 m/s crossing, 15 m ahead. Measured: confirmed at 0.05 s (third scan), velocity error
  // 0.081 m/s 1 s later, position RMSE 0.015 m over the run.
  Simulation sim(Hovering({{{15.0, -6.0}, {0.0, 3.0}, 0.5}}, 4.0));
  double velocity_error_at_1s = -1;
  while (!sim.done()) {
    sim.Step();
    if (velocity_error_at_1s < 0 && sim.time_s() >= 1.0 + sim.metrics().objects[0].first_confirmed_s) {
      const int j = sim.TrackOf(0);
      ASSERT_GE(j, 0);
      velocity_error_at_1s = (sim.perception().tracks()[j].velocity_mps - Eigen::Vector2d(0.0, 3.0)).norm();
    }
  }
  const ObjectMetrics& m = sim.metrics().objects[0];
  RecordProperty("velocity_error_after_1s_mps", std::to_string(velocity_error_at_1s));
  RecordProperty("position_rmse_m", std::to_string(m.position_rmse_m()));
  EXPECT_LT(m.first_confirmed_s, 0.2);
  EXPECT_GE(velocity_error_at_1s, 0.0);
  EXPECT_LT(velocity_error_at_1s, 0.2);
  EXPECT_LT(m.position_rmse_m(), 0.1);
  EXPECT_EQ(m.tracked_cycles, m.in_range_cycles - 2);  // all but the first two scans (M of N = 3)
}

TEST(Tracking, TwoObjectsCrossingPathsKeepTheirIds) {
  // Parallel tracks at 10 m and 14 m; they pass in bearing (the nearer hides the farther) at t = 3 s.
  Simulation sim(Hovering({{{10.0, -6.0}, {0.0, 2.0}, 0.5}, {{14.0, 6.0}, {0.0, -2.0}, 0.5}}, 6.0));
  int id[2] = {-1, -1};
  int changes = 0;
  while (!sim.done()) {
    sim.Step();
    for (std::size_t i = 0; i < 2; ++i) {
      const int j = sim.TrackOf(i);
      if (j < 0) continue;
      const int now = sim.perception().tracks()[j].id;
      if (id[i] >= 0 && now != id[i]) ++changes;
      id[i] = now;
      // A track that says it holds object i is near object i.
      EXPECT_LT((sim.perception().tracks()[j].position_m - sim.objects()[i].center_m).norm(), 0.5);
    }
  }
  EXPECT_EQ(changes, 0);
  EXPECT_NE(id[0], id[1]);
  EXPECT_GE(id[0], 1);
}

TEST(Tracking, TrackLeavingTheFieldOfViewIsRememberedForTheMemoryTime) {
  // An object passes the hovering UAV on its right and goes into the 90° blind zone behind it.
  Config c = Hovering({{{8.0, 4.0}, {-3.0, 0.0}, 0.5}}, 10.0);
  const double memory = c.perception.tracking.memory_s;
  Simulation sim(c);
  double last_seen = -1, gone_at = -1;
  int id = -1;
  while (!sim.done()) {
    sim.Step();
    if (sim.step_index() % 25 != 1) continue;  // just after each perception cycle
    bool detected = false;
    for (const Detection& d : sim.perception().detections()) detected |= d.truth_object == 0;
    if (detected) last_seen = sim.time_s();
    const std::vector<Track>& tracks = sim.perception().tracks();
    if (id < 0 && !tracks.empty() && tracks[0].confirmed) id = tracks[0].id;
    const bool held = std::any_of(tracks.begin(), tracks.end(), [&](const Track& t) { return t.id == id; });
    if (id >= 0 && !held && gone_at < 0) gone_at = sim.time_s();
  }
  ASSERT_GT(last_seen, 0.0);
  ASSERT_GT(gone_at, 0.0);
  EXPECT_GT(sim.objects()[0].center_m.x(), -30.0);  // still within range, just unseen
  EXPECT_NEAR(gone_at - last_seen, memory, 0.05);
}

TEST(Tracking, PaperScenarioConfirmsBothObjectsWithinHalfASecondOfComingInRange) {
  Simulation sim{Config{}};
  sim.Run();
  for (const ObjectMetrics& m : sim.metrics().objects) {
    ASSERT_FALSE(std::isnan(m.first_in_range_s));
    EXPECT_LE(m.first_confirmed_s - m.first_in_range_s, 0.5);
  }
}

TEST(Tracking, GroundTruthModeGivesExactTracks) {
  Config c;
  c.perception.mode = PerceptionMode::kGroundTruth;
  Simulation sim(c);
  for (int i = 0; i < 5000; ++i) sim.Step();
  const std::vector<Track>& tracks = sim.perception().tracks();
  ASSERT_EQ(tracks.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_TRUE(tracks[i].confirmed);
    EXPECT_LT((tracks[i].position_m - ObjectAt(c.scenario.objects[i], tracks[i].time_s).center_m).norm(), 1e-12);
    EXPECT_EQ(tracks[i].velocity_mps, c.scenario.objects[i].velocity_mps);
    EXPECT_EQ(tracks[i].radius_m, c.scenario.objects[i].radius_m);
  }
}

TEST(Tracking, SameSeedSameTracksOtherEncounterOtherNoise) {
  Config a;
  a.scenario.duration_s = 6.0;
  Simulation s1(a), s2(a);
  s1.Run();
  s2.Run();
  ASSERT_EQ(s1.perception().tracks().size(), s2.perception().tracks().size());
  for (std::size_t i = 0; i < s1.perception().tracks().size(); ++i) {
    EXPECT_EQ(s1.perception().tracks()[i].position_m, s2.perception().tracks()[i].position_m);
  }
  Config b = a;
  b.sim.encounter = 1;
  Simulation s3(b);
  s3.Run();
  EXPECT_NE(s1.perception().tracks()[0].position_m, s3.perception().tracks()[0].position_m);
}

}  // namespace
}  // namespace saa::engine
