// Guidance-law solve latency (issue 4 target: p50 ≤ 10 µs with 2 threats, globally optimal).
// Per-solve times are taken with steady_clock around each call (≈ 20 ns overhead) over a pool
// of random threat sets built outside the timed loop; p50/p99 are reported as counters.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <vector>

#include <benchmark/benchmark.h>

#include "avoiders/guidance.h"
#include "engine/rng.h"

namespace saa::avoiders {
namespace {

std::vector<engine::Threat> RandomThreats(int n, std::uint64_t k) {
  const engine::CounterRng rng(5, k, engine::Stream::kGeometry);
  std::uint64_t j = 0;
  auto u = [&](double lo, double hi) { return lo + (hi - lo) * engine::UniformOpen01(rng.Words(0, j++)[0]); };
  std::vector<engine::Threat> out;
  for (int i = 0; i < n; ++i) {
    engine::Threat t;
    const double bearing = u(-std::numbers::pi, std::numbers::pi), range = u(3, 20);
    t.position_m = range * Eigen::Vector2d(std::cos(bearing), std::sin(bearing));
    t.velocity_mps = u(0, 4) * Eigen::Vector2d(std::cos(u(-3.14, 3.14)), std::sin(u(-3.14, 3.14)));
    t.radius_m = u(0.3, 2);
    t.engagement = engine::Engage({0, 0}, {1, 0}, t.position_m, t.velocity_mps, t.radius_m, engine::ZonesConfig{},
                                  engine::TtcModel::kPaper);
    out.push_back(t);
  }
  return out;
}

void Run(benchmark::State& state, GuidanceConfig::Solver solver) {
  GuidanceConfig c;
  c.solver = solver;
  GuidanceAvoider g(c);
  const int n = static_cast<int>(state.range(0));
  std::vector<std::vector<engine::Threat>> pool;
  for (std::uint64_t k = 0; k < 256; ++k) pool.push_back(RandomThreats(n, k));
  std::vector<double> us;
  us.reserve(1 << 20);
  std::size_t i = 0;
  long evaluations = 0;
  for (auto _ : state) {
    AvoiderInput in;
    in.uav_velocity_mps = {1, 0};
    in.r_max_mps = 1.5;
    in.threats = pool[i++ % pool.size()];
    const auto t0 = std::chrono::steady_clock::now();
    const AvoiderOutput out = g.Command(in);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(out);
    evaluations += out.evaluations;
    if (us.size() < us.capacity()) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  std::sort(us.begin(), us.end());
  state.counters["p50_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[us.size() * 99 / 100];
  state.counters["evals"] = static_cast<double>(evaluations) / static_cast<double>(state.iterations());
}

void BM_GuidanceNlopt(benchmark::State& state) { Run(state, GuidanceConfig::Solver::kNlopt); }
void BM_GuidanceExact(benchmark::State& state) { Run(state, GuidanceConfig::Solver::kExact); }
BENCHMARK(BM_GuidanceNlopt)->Arg(1)->Arg(2)->Arg(5)->Arg(10)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GuidanceExact)->Arg(1)->Arg(2)->Arg(5)->Arg(10)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace saa::avoiders

BENCHMARK_MAIN();
