// Benchmarks of the sensing chain. Scenes are built outside the timed loops.
// Targets: one scan and one perception update with 10 objects, ≤ 20 µs each.

#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "engine/angles.h"
#include "engine/perception.h"

namespace saa::engine {
namespace {

StateVector Pose() {
  StateVector x = StateVector::Zero();
  x[state::kZ] = -2.0;
  x[state::kRoll] = 0.05;
  x[state::kPitch] = -0.08;
  x[state::kYaw] = 0.3;
  return x;
}

// n objects of 0.5–2 m radius spread 5–28 m around the UAV (most in the field of view).
std::vector<ObjectState> Scene(int n) {
  std::vector<ObjectState> objects;
  for (int i = 0; i < n; ++i) {
    const double bearing = DegToRad(-150.0 + 300.0 * (i + 0.5) / n), range = 5.0 + 23.0 * ((i * 7) % n) / n;
    objects.push_back({{range * std::cos(bearing), range * std::sin(bearing)}, {1.0, -0.5}, 0.5 + 1.5 * ((i * 3) % n) / n});
  }
  return objects;
}

void BM_LidarScan(benchmark::State& state) {
  const Lidar lidar{LidarConfig{}};
  LidarScan scan = lidar.MakeScan();
  const std::vector<ObjectState> objects = Scene(static_cast<int>(state.range(0)));
  const CounterRng rng(1, 0, Stream::kLidarNoise);
  std::uint64_t s = 0;
  for (auto _ : state) {
    lidar.Scan(Pose(), objects, s++, &rng, scan);
    benchmark::DoNotOptimize(scan.range_m.data());
  }
  state.counters["beams_hit"] = static_cast<double>(scan.hit_beams.size());
}
BENCHMARK(BM_LidarScan)->Arg(1)->Arg(10)->Arg(100)->Unit(benchmark::kMicrosecond);

// The reference the interval method replaces: every beam against every object (no noise).
void BM_LidarScanBruteForce(benchmark::State& state) {
  const std::vector<ObjectState> objects = Scene(static_cast<int>(state.range(0)));
  const LidarConfig c;
  std::vector<double> ranges(c.beams());
  for (auto _ : state) {
    const StateVector x = Pose();
    const Eigen::Matrix3d r = BodyToWorld(x[state::kRoll], x[state::kPitch], x[state::kYaw]);
    for (int k = 0; k < c.beams(); ++k) {
      const double a = DegToRad(-135.0 + 0.25 * k);
      const Eigen::Vector2d d = (r * Eigen::Vector3d(std::cos(a), std::sin(a), 0.0)).head<2>();
      double best = std::numeric_limits<double>::infinity();
      for (const ObjectState& o : objects) {
        const Eigen::Vector2d f = x.head<2>() - o.center_m;
        const double aa = d.squaredNorm(), bb = d.dot(f), cc = f.squaredNorm() - o.radius_m * o.radius_m;
        const double disc = bb * bb - aa * cc;
        if (disc >= 0) best = std::min(best, (-bb - std::sqrt(disc)) / aa);
      }
      ranges[k] = best;
    }
    benchmark::DoNotOptimize(ranges.data());
  }
}
BENCHMARK(BM_LidarScanBruteForce)->Arg(1)->Arg(10)->Arg(100)->Unit(benchmark::kMicrosecond);

// Scan + segmentation + circle fits + tracker update, in steady state (tracks established).
// Each object circles its base point at 1 m/s (radius 2 m), so the scene stays in view forever;
// computing the n positions (2n sin/cos) is inside the timed loop and costs ~0.2 µs at n = 10.
void BM_PerceptionUpdate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const std::vector<ObjectState> base = Scene(n);
  std::vector<ObjectState> objects = base;
  Perception perception(PerceptionConfig{}, objects.size(), CounterRng(1, 0, Stream::kLidarNoise));
  double t = 0.0;
  const auto advance = [&] {
    t += 0.025;
    for (std::size_t i = 0; i < objects.size(); ++i) {
      const double phase = 0.5 * t + static_cast<double>(i);
      objects[i].center_m = base[i].center_m + 2.0 * Eigen::Vector2d(std::cos(phase), std::sin(phase));
      objects[i].velocity_mps = Eigen::Vector2d(-std::sin(phase), std::cos(phase));
    }
  };
  for (int i = 0; i < 40; ++i) advance(), perception.Update(t, Pose(), objects);
  for (auto _ : state) {
    advance();
    perception.Update(t, Pose(), objects);
    benchmark::DoNotOptimize(perception.tracks().data());
  }
  state.counters["tracks"] = static_cast<double>(perception.tracks().size());
  state.counters["detections"] = static_cast<double>(perception.detections().size());
}
BENCHMARK(BM_PerceptionUpdate)->Arg(1)->Arg(10)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace saa::engine

BENCHMARK_MAIN();
