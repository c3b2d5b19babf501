#include "engine/detection.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "engine/angles.h"

namespace saa::engine {
namespace {

StateVector Level() {
  StateVector x = StateVector::Zero();
  x[state::kZ] = -2.0;
  return x;
}

TEST(CircleFit, RecoversANoiselessArc) {
  for (const double arc_deg : {20.0, 90.0, 170.0}) {
    std::vector<Eigen::Vector2d> pts;
    const Eigen::Vector2d c(3.0, -7.0);
    for (int i = 0; i <= 30; ++i) {
      const double a = DegToRad(200.0 + arc_deg * i / 30.0);
      pts.emplace_back(c + 1.7 * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
    CircleFit fit;
    ASSERT_TRUE(FitCircle(pts.data(), static_cast<int>(pts.size()), 0.01, fit));
    EXPECT_LT((fit.center_m - c).norm(), 1e-3) << arc_deg;
    EXPECT_NEAR(fit.radius_m, 1.7, 1e-3) << arc_deg;
  }
}

TEST(CircleFit, RejectsDegenerateInput) {
  CircleFit fit;
  const std::vector<Eigen::Vector2d> two{{0, 0}, {1, 1}}, line{{0, 0}, {1, 0}, {2, 0}, {3, 0}};
  EXPECT_FALSE(FitCircle(two.data(), 2, 0.01, fit));
  EXPECT_FALSE(FitCircle(line.data(), 4, 0.01, fit) && fit.radius_m < 1e6);
}

TEST(Detector, NoiselessScanOfOneCylinderGivesItsCircle) {
  const Lidar lidar{LidarConfig{}};
  LidarScan scan = lidar.MakeScan();
  const std::vector<ObjectState> objects{{{10.0, 2.0}, {0, 0}, 1.0}, {{4.0, -6.0}, {0, 0}, 0.4}};
  lidar.Scan(Level(), objects, 0, nullptr, scan);
  Detector detector(DetectionConfig{}, LidarConfig{}.beams(), DegToRad(LidarConfig{}.resolution_deg));
  std::vector<Detection> out;
  detector.Detect(scan, out);
  ASSERT_EQ(out.size(), 2u);
  for (const Detection& d : out) {
    ASSERT_GE(d.truth_object, 0);
    const ObjectState& o = objects[static_cast<std::size_t>(d.truth_object)];
    EXPECT_TRUE(d.fitted);
    EXPECT_FALSE(d.truncated);
    EXPECT_LT((d.center_m - o.center_m).norm(), 1e-3);
    EXPECT_NEAR(d.radius_m, o.radius_m, 1e-3);
  }
}

TEST(Detector, CentreErrorWithDefaultNoiseForAOneMetreObjectAtTenMetres) {
  // Measured: mean centre error 5.1 mm over 400 scans (bound 5 cm). The raw centroid of the
  // points lies on the sensor's side of the object, more than 0.5 m short of the centre.
  const Lidar lidar{LidarConfig{}};
  LidarScan scan = lidar.MakeScan();
  Detector detector(DetectionConfig{}, LidarConfig{}.beams(), DegToRad(LidarConfig{}.resolution_deg));
  std::vector<Detection> out;
  const CounterRng rng(3, 0, Stream::kLidarNoise);
  const Eigen::Vector2d c(10.0, 0.0);
  double sum = 0, centroid_gap = 0;
  const int n = 400;
  for (int s = 0; s < n; ++s) {
    lidar.Scan(Level(), std::vector<ObjectState>{{c, {0, 0}, 1.0}}, static_cast<std::uint64_t>(s), &rng, scan);
    detector.Detect(scan, out);
    ASSERT_EQ(out.size(), 1u);
    ASSERT_TRUE(out[0].fitted);
    sum += (out[0].center_m - c).norm();
    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
    for (int k : scan.hit_beams) centroid += scan.Point(k);
    centroid_gap += (c - centroid / static_cast<double>(scan.hit_beams.size())).norm();
  }
  RecordProperty("mean_centre_error_m", std::to_string(sum / n));
  EXPECT_LT(sum / n, 0.05);
  EXPECT_GT(centroid_gap / n, 0.5);
}

TEST(Detector, ClustersTooSmallToFitGetAnExplicitEstimate) {
  // A 10 cm pole at 20 m spans 2–3 beams: not fitted; the centre is placed behind the returns.
  const Lidar lidar{LidarConfig{}};
  LidarScan scan = lidar.MakeScan();
  const Eigen::Vector2d c(20.0, 0.0);
  lidar.Scan(Level(), std::vector<ObjectState>{{c, {0, 0}, 0.1}}, 0, nullptr, scan);
  ASSERT_GE(scan.hit_beams.size(), 2u);
  ASSERT_LT(scan.hit_beams.size(), 5u);
  Detector detector(DetectionConfig{}, LidarConfig{}.beams(), DegToRad(LidarConfig{}.resolution_deg));
  std::vector<Detection> out;
  detector.Detect(scan, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].fitted);
  EXPECT_DOUBLE_EQ(out[0].radius_m, DetectionConfig{}.default_radius_m);
  EXPECT_GT(out[0].center_m.x(), out[0].surface_m.x());  // behind the surface, seen from the sensor
  EXPECT_NEAR(out[0].center_m.y(), 0.0, 1e-9);
}

TEST(Detector, TouchingObjectsSplitAtTheirRangeJump) {
  // Two cylinders side by side at different ranges: the breakpoint detector separates them.
  const Lidar lidar{LidarConfig{}};
  LidarScan scan = lidar.MakeScan();
  const std::vector<ObjectState> objects{{{8.0, 0.0}, {0, 0}, 1.0}, {{14.0, 2.6}, {0, 0}, 1.0}};
  lidar.Scan(Level(), objects, 0, nullptr, scan);
  Detector detector(DetectionConfig{}, LidarConfig{}.beams(), DegToRad(LidarConfig{}.resolution_deg));
  std::vector<Detection> out;
  detector.Detect(scan, out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NE(out[0].truth_object, out[1].truth_object);
  for (const Detection& d : out) {
    // The farther object is partly hidden behind the nearer: flagged as truncated.
    EXPECT_EQ(d.truncated, d.truth_object == 1);
  }
}

}  // namespace
}  // namespace saa::engine
