// The contract every registered avoider keeps (OMPL-style: one suite over the whole registry).

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "avoiders/avoider.h"
#include "engine/lidar.h"
#include "engine/rng.h"

namespace saa::avoiders {
namespace {

std::vector<engine::Threat> Threats(int n, std::uint64_t k) {
  const engine::CounterRng rng(21, k, engine::Stream::kGeometry);
  std::uint64_t j = 0;
  auto u = [&](double lo, double hi) { return lo + (hi - lo) * engine::UniformOpen01(rng.Words(0, j++)[0]); };
  std::vector<engine::Threat> out;
  for (int i = 0; i < n; ++i) {
    engine::Threat t;
    const double bearing = u(-3.14, 3.14), range = u(2.5, 20);
    t.position_m = range * Eigen::Vector2d(std::cos(bearing), std::sin(bearing));
    t.velocity_mps = u(0, 4) * Eigen::Vector2d(std::cos(u(-3.14, 3.14)), std::sin(u(-3.14, 3.14)));
    t.radius_m = u(0.2, 2);
    t.track_id = i + 1;
    t.engagement = engine::Engage({0, 0}, {1, 0}, t.position_m, t.velocity_mps, t.radius_m, engine::ZonesConfig{},
                                  engine::TtcModel::kPaper);
    out.push_back(t);
  }
  return out;
}

// The same objects as tracks and as a LIDAR scan, so that every avoider sees them whichever
// input it reads (threats, tracks or range returns).
struct Scene {
  std::vector<engine::Track> tracks;
  engine::LidarScan scan;
};

Scene SceneOf(const std::vector<engine::Threat>& threats) {
  Scene s;
  std::vector<engine::ObjectState> objects;
  for (const engine::Threat& t : threats) {
    engine::Track tr;
    tr.id = t.track_id;
    tr.position_m = t.position_m;
    tr.velocity_mps = t.velocity_mps;
    tr.radius_m = t.radius_m;
    tr.confirmed = true;
    s.tracks.push_back(tr);
    objects.push_back({t.position_m, t.velocity_mps, t.radius_m});
  }
  const engine::Lidar lidar{engine::LidarConfig{}};
  s.scan = lidar.MakeScan();
  engine::StateVector x = engine::StateVector::Zero();
  x[engine::state::kZ] = -2.0;
  x[engine::state::kVx] = 1.0;
  x[engine::state::kVy] = 0.2;
  x[engine::state::kYaw] = 0.2;
  lidar.Scan(x, objects, 0, nullptr, s.scan);
  return s;
}

AvoiderInput Input(const std::vector<engine::Threat>& threats, const Scene* scene = nullptr) {
  AvoiderInput in;
  if (scene) in.tracks = scene->tracks, in.scan = &scene->scan;
  in.uav_velocity_mps = {1.0, 0.2};
  in.uav_yaw_rad = 0.2;
  in.yaw_at_onset_rad = 0.1;
  in.altitude_m = 2.0;
  in.pilot_velocity_mps = {1.2, 0.3};  // within r_max
  in.r_max_mps = 1.5;
  in.threats = threats;
  return in;
}

class AvoiderContract : public ::testing::TestWithParam<std::string> {
 protected:
  std::unique_ptr<Avoider> Make() const { return MakeAvoider(GetParam(), engine::Config{}); }
};

TEST_P(AvoiderContract, NameMatchesTheRegistry) { EXPECT_EQ(Make()->name(), GetParam()); }

TEST_P(AvoiderContract, FiniteBoundedDeterministicCommands) {
  const std::unique_ptr<Avoider> a = Make(), b = Make();
  int changed = 0;  // commands that differ from the pilot's: the avoider reacted
  for (int n : {1, 2, 5, 10}) {
    for (std::uint64_t k = 0; k < 20; ++k) {
      const std::vector<engine::Threat> threats = Threats(n, k);
      const Scene scene = SceneOf(threats);
      const AvoiderOutput out = a->Command(Input(threats, &scene));
      ASSERT_TRUE(out.velocity_mps.allFinite()) << n << " threats, set " << k;
      EXPECT_LE(out.velocity_mps.norm(), 1.5 + 1e-9) << n << " threats, set " << k;
      EXPECT_EQ(b->Command(Input(threats, &scene)).velocity_mps, out.velocity_mps);  // same input, same answer
      changed += out.velocity_mps != Eigen::Vector2d(1.2, 0.3);
    }
  }
  if (GetParam() != "none") {
    EXPECT_GT(changed, 10) << "never reacted to any of 80 scenes";
  }
}

TEST_P(AvoiderContract, NoThreatsFollowsThePilot) {
  const std::vector<engine::Threat> none;
  EXPECT_EQ(Make()->Command(Input(none)).velocity_mps, Eigen::Vector2d(1.2, 0.3));
}

TEST_P(AvoiderContract, ResetForgetsState) {
  const std::unique_ptr<Avoider> a = Make();
  const std::vector<engine::Threat> threats = Threats(3, 7);
  const Scene scene = SceneOf(threats);
  const Eigen::Vector2d first = a->Command(Input(threats, &scene)).velocity_mps;
  for (std::uint64_t k = 0; k < 5; ++k) {
    const std::vector<engine::Threat> other = Threats(2, k);
    const Scene s = SceneOf(other);
    a->Command(Input(other, &s));
  }
  a->Reset();
  EXPECT_EQ(a->Command(Input(threats, &scene)).velocity_mps, first);
  for (const auto& s : a->solver_statuses()) EXPECT_LE(s.count, 1) << s.status;  // counts restart too
}

INSTANTIATE_TEST_SUITE_P(Registry, AvoiderContract, ::testing::ValuesIn(AvoiderNames()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace
}  // namespace saa::avoiders
