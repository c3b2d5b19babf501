#include "engine/lidar.h"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "engine/angles.h"

namespace saa::engine {
namespace {

using namespace state;

StateVector Pose(double x, double y, double roll_deg, double pitch_deg, double yaw_deg) {
  StateVector s = StateVector::Zero();
  s[kX] = x, s[kY] = y, s[kZ] = -2.0;
  s[kRoll] = DegToRad(roll_deg), s[kPitch] = DegToRad(pitch_deg), s[kYaw] = DegToRad(yaw_deg);
  return s;
}

// Brute force: every beam against every object, nearest positive root within range.
std::vector<double> BruteForce(const LidarConfig& c, const StateVector& x, const std::vector<ObjectState>& objects) {
  const Eigen::Matrix3d r = BodyToWorld(x[kRoll], x[kPitch], x[kYaw]);
  std::vector<double> out(c.beams(), std::numeric_limits<double>::infinity());
  for (int k = 0; k < c.beams(); ++k) {
    const double a = DegToRad(-c.fov_deg / 2 + k * c.resolution_deg);
    const Eigen::Vector3d d = r * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0);
    for (const ObjectState& o : objects) {
      const Eigen::Vector2d f = x.head<2>() - o.center_m;
      const double aa = d.head<2>().squaredNorm(), bb = d.head<2>().dot(f), cc = f.squaredNorm() - o.radius_m * o.radius_m;
      const double disc = bb * bb - aa * cc;
      if (disc < 0) continue;
      double s = (-bb - std::sqrt(disc)) / aa;
      if (s < 0) s = (-bb + std::sqrt(disc)) / aa;
      if (s >= c.range_min_m && s <= c.range_max_m) out[k] = std::min(out[k], s);
    }
  }
  return out;
}

TEST(Lidar, HasTheUtm30lxGeometry) {
  const LidarConfig c;
  EXPECT_EQ(c.beams(), 1081);
  const LidarScan s = Lidar(c).MakeScan();
  EXPECT_NEAR(RadToDeg(s.first_angle_rad), -135.0, 1e-12);
  EXPECT_NEAR(RadToDeg(s.step_rad), 0.25, 1e-12);
}

TEST(Lidar, NoiselessRangesEqualTheAnalyticRayCircleDistance) {
  // Random scenes, level and tilted, against the all-beams × all-objects brute force.
  const LidarConfig c;
  const Lidar lidar(c);
  LidarScan scan = lidar.MakeScan();
  std::uint64_t state = 12345;
  const auto uniform = [&](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(state >> 11) * 0x1.0p-53;
  };
  for (int trial = 0; trial < 50; ++trial) {
    const StateVector x = Pose(uniform(-5, 5), uniform(-5, 5), uniform(-20, 20), uniform(-20, 20), uniform(-180, 180));
    std::vector<ObjectState> objects;
    for (int i = 0; i < 12; ++i) objects.push_back({{uniform(-35, 35), uniform(-35, 35)}, {0, 0}, uniform(0.2, 3.0)});
    lidar.Scan(x, objects, 0, nullptr, scan);
    const std::vector<double> expected = BruteForce(c, x, objects);
    int hits = 0;
    for (int k = 0; k < c.beams(); ++k) {
      if (std::isinf(expected[k])) {
        EXPECT_TRUE(std::isinf(scan.range_m[k])) << "trial " << trial << " beam " << k;
      } else {
        ++hits;
        EXPECT_NEAR(scan.range_m[k], expected[k], 1e-9) << "trial " << trial << " beam " << k;
      }
    }
    EXPECT_EQ(static_cast<int>(scan.hit_beams.size()), hits);
  }
}

TEST(Lidar, RollTiltsTheScanPlaneAsTheAnalyticResultSays) {
  // Rolled 10°, facing north: the nose beam stays horizontal (range D − λ); the beam to the
  // right tilts down by 10°, so it travels (D − λ) / cos 10° to reach the same cylinder.
  const LidarConfig c;
  const Lidar lidar(c);
  LidarScan scan = lidar.MakeScan();
  const double d = 8.0, lambda = 1.0;
  const std::vector<ObjectState> ahead{{{d, 0.0}, {0, 0}, lambda}}, right{{{0.0, d}, {0, 0}, lambda}};
  lidar.Scan(Pose(0, 0, 10, 0, 0), ahead, 0, nullptr, scan);
  EXPECT_NEAR(scan.range_m[540], d - lambda, 1e-9);
  lidar.Scan(Pose(0, 0, 10, 0, 0), right, 0, nullptr, scan);
  EXPECT_NEAR(scan.range_m[540 + 360], (d - lambda) / std::cos(DegToRad(10)), 1e-9);
  lidar.Scan(Pose(0, 0, 0, 0, 0), right, 0, nullptr, scan);
  EXPECT_NEAR(scan.range_m[540 + 360], d - lambda, 1e-9);
}

TEST(Lidar, NearerObjectOccludesTheFartherOne) {
  const Lidar lidar{LidarConfig{}};
  LidarScan scan = lidar.MakeScan();
  const std::vector<ObjectState> objects{{{12.0, 0.0}, {0, 0}, 1.0}, {{5.0, 0.0}, {0, 0}, 1.5}};
  lidar.Scan(Pose(0, 0, 0, 0, 0), objects, 0, nullptr, scan);
  for (int k : scan.hit_beams) EXPECT_EQ(scan.object[k], 1) << "beam " << k << " saw the hidden object";
  EXPECT_GT(scan.hit_beams.size(), 10u);
}

TEST(Lidar, ObjectJustOutsideTheFieldOfViewIsNotSeen) {
  const Lidar lidar{LidarConfig{}};
  LidarScan scan = lidar.MakeScan();
  const double dist = 10.0, radius = 0.5, half = RadToDeg(std::asin(radius / dist));
  const auto at_bearing = [&](double deg) {
    return std::vector<ObjectState>{{{dist * std::cos(DegToRad(deg)), dist * std::sin(DegToRad(deg))}, {0, 0}, radius}};
  };
  lidar.Scan(Pose(0, 0, 0, 0, 0), at_bearing(135.0 + half + 0.05), 0, nullptr, scan);
  EXPECT_TRUE(scan.hit_beams.empty());
  lidar.Scan(Pose(0, 0, 0, 0, 0), at_bearing(-135.0 - half - 0.05), 0, nullptr, scan);
  EXPECT_TRUE(scan.hit_beams.empty());
  lidar.Scan(Pose(0, 0, 0, 0, 0), at_bearing(135.0 + half - 0.3), 0, nullptr, scan);
  EXPECT_FALSE(scan.hit_beams.empty());
  EXPECT_EQ(scan.hit_beams.back(), 1080);
}

TEST(Lidar, ObjectsBeyondRangeAreNotSeen) {
  const Lidar lidar{LidarConfig{}};
  LidarScan scan = lidar.MakeScan();
  lidar.Scan(Pose(0, 0, 0, 0, 0), std::vector<ObjectState>{{{31.1, 0.0}, {0, 0}, 1.0}}, 0, nullptr, scan);
  EXPECT_TRUE(scan.hit_beams.empty());
  lidar.Scan(Pose(0, 0, 0, 0, 0), std::vector<ObjectState>{{{30.9, 0.0}, {0, 0}, 1.0}}, 0, nullptr, scan);
  EXPECT_FALSE(scan.hit_beams.empty());
}

TEST(Lidar, NoiseHasTheConfiguredSigmaAndIsKeyedByScanAndBeam) {
  LidarConfig c;
  const Lidar lidar(c);
  LidarScan scan = lidar.MakeScan();
  const CounterRng rng(7, 3, Stream::kLidarNoise);
  const std::vector<ObjectState> near{{{5.0, 0.0}, {0, 0}, 3.0}}, far{{{20.0, 0.0}, {0, 0}, 3.0}};
  for (const auto& [objects, sigma] : {std::pair{near, 0.01}, std::pair{far, 0.03}}) {
    const std::vector<double> exact = BruteForce(c, Pose(0, 0, 0, 0, 0), objects);
    double sum = 0, sum2 = 0;
    int n = 0;
    for (std::uint64_t s = 0; s < 40; ++s) {
      lidar.Scan(Pose(0, 0, 0, 0, 0), objects, s, &rng, scan);
      for (int k : scan.hit_beams) {
        const double e = scan.range_m[k] - exact[k];
        sum += e, sum2 += e * e, ++n;
      }
    }
    const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
    EXPECT_GT(n, 1000);
    EXPECT_NEAR(mean, 0.0, 4 * sigma / std::sqrt(n));
    EXPECT_NEAR(sd, sigma, 0.05 * sigma);
  }
  // The draw of beam k in scan s does not depend on what else is in the scene (paired runs).
  LidarScan other = lidar.MakeScan();
  lidar.Scan(Pose(0, 0, 0, 0, 0), near, 5, &rng, scan);
  std::vector<ObjectState> with_extra = near;
  with_extra.push_back({{0.0, 10.0}, {0, 0}, 1.0});
  lidar.Scan(Pose(0, 0, 0, 0, 0), with_extra, 5, &rng, other);
  for (int k : scan.hit_beams) EXPECT_EQ(scan.range_m[k], other.range_m[k]);
  // A different encounter draws different noise.
  const CounterRng rng2(7, 4, Stream::kLidarNoise);
  lidar.Scan(Pose(0, 0, 0, 0, 0), near, 5, &rng2, other);
  EXPECT_NE(scan.range_m[540], other.range_m[540]);
}

TEST(Lidar, DropoutRemovesTheConfiguredShareOfReturns) {
  LidarConfig c;
  c.dropout_probability = 0.2;
  const Lidar lidar(c);
  LidarScan scan = lidar.MakeScan();
  const CounterRng rng(1, 0, Stream::kLidarNoise);
  int hits = 0, returns = 0;
  for (std::uint64_t s = 0; s < 50; ++s) {
    lidar.Scan(Pose(0, 0, 0, 0, 0), std::vector<ObjectState>{{{6.0, 0.0}, {0, 0}, 2.0}}, s, &rng, scan);
    for (int k : scan.hit_beams) ++hits, returns += scan.has_return(k);
  }
  EXPECT_NEAR(1.0 - static_cast<double>(returns) / hits, 0.2, 0.02);
}

}  // namespace
}  // namespace saa::engine
