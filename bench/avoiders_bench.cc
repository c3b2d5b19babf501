// Avoider solve latency.
// - BM_Guidance*: the guidance law alone (target: p50 ≤ 10 µs with 2 threats).
// - BM_Avoider/<name>/<threats>: every registered avoider through its full Command(), over
//   episodes of 40 consecutive calls 25 ms apart (the LIDAR rate) in which the UAV and the
//   objects move on, so warm starts see what they see in flight; Reset() between episodes.
//   Inputs (tracks, threats, a LIDAR scan of the objects) are built outside the timed region.
//   Targets: mpc p50 ≤ 3 ms at N = 20 with 2 threats; field and velocity_limit ≤ 2 µs;
//   vo ≤ 10 µs.
// Per-solve times are taken with steady_clock around each call (≈ 20 ns overhead); p50/p99 are
// reported as counters, over every call and (solver_p50_us, solver_p99_us) over the calls that
// spent solver iterations, with their share of the calls (solver_share).

#include <algorithm>
#include <memory>
#include <string>
#include <chrono>
#include <cmath>
#include <numbers>
#include <vector>

#include <benchmark/benchmark.h>

#include "avoiders/guidance.h"
#include "engine/lidar.h"
#include "engine/world.h"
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

// One call of an episode: the input and what it points to.
struct Frame {
  AvoiderInput in;
  std::vector<engine::Threat> threats;
  std::vector<engine::Track> tracks;
  engine::LidarScan scan;
};

// Episode k with n objects: call s at t = 0.025 s; UAV flying north at 1.2 m/s, objects at
// constant velocity from RandomThreats (ranges 3–20 m, speeds 0–4 m/s).
std::vector<Frame> Episode(int n, std::uint64_t k, const engine::Lidar& lidar) {
  const std::vector<engine::Threat> start = RandomThreats(n, 1000 + k);
  std::vector<Frame> frames(40);
  for (int s = 0; s < 40; ++s) {
    Frame& f = frames[static_cast<std::size_t>(s)];
    const double t = 0.025 * s;
    const Eigen::Vector2d p(1.2 * t, 0.0), v(1.2, 0.0);
    std::vector<engine::ObjectState> objects;
    for (const engine::Threat& t0 : start) {
      engine::Threat th = t0;
      th.position_m = t0.position_m + t * t0.velocity_mps;
      th.engagement = engine::Engage(p, v, th.position_m, th.velocity_mps, th.radius_m, engine::ZonesConfig{},
                                     engine::TtcModel::kPaper);
      f.threats.push_back(th);
      engine::Track tr;
      tr.id = th.track_id = static_cast<int>(f.tracks.size()) + 1;
      tr.position_m = th.position_m;
      tr.velocity_mps = th.velocity_mps;
      tr.radius_m = th.radius_m;
      tr.confirmed = true;
      f.tracks.push_back(tr);
      engine::ObjectState o;
      o.center_m = th.position_m;
      o.velocity_mps = th.velocity_mps;
      o.radius_m = th.radius_m;
      objects.push_back(o);
    }
    engine::StateVector x = engine::StateVector::Zero();
    x[engine::state::kX] = p.x();
    x[engine::state::kZ] = -2.0;
    x[engine::state::kVx] = v.x();
    f.scan = lidar.MakeScan();
    lidar.Scan(x, objects, static_cast<std::uint64_t>(s), nullptr, f.scan);
    f.in.t_s = t;
    f.in.uav_position_m = p;
    f.in.uav_velocity_mps = v;
    f.in.altitude_m = 2.0;
    f.in.pilot_velocity_mps = {1.2, 0.0};
    f.in.r_max_mps = 1.5;
  }
  for (Frame& f : frames) {  // spans after the vectors stop moving
    f.in.threats = f.threats;
    f.in.tracks = f.tracks;
    f.in.scan = &f.scan;
  }
  return frames;
}

void BM_Avoider(benchmark::State& state, const std::string& name) {
  const engine::Config config;
  const std::unique_ptr<Avoider> avoider = MakeAvoider(name, config);
  const engine::Lidar lidar(config.perception.lidar);
  const int n = static_cast<int>(state.range(0));
  std::vector<std::vector<Frame>> episodes;
  for (std::uint64_t k = 0; k < 24; ++k) episodes.push_back(Episode(n, k, lidar));
  std::vector<double> us, solver_us;  // every call; the calls that spent solver iterations
  us.reserve(1 << 20);
  solver_us.reserve(1 << 20);
  std::size_t e = 0, s = 0;
  long evaluations = 0, fallbacks = 0, stopped = 0;
  for (auto _ : state) {
    if (s == 0) avoider->Reset();
    const Frame& f = episodes[e][s];
    const auto t0 = std::chrono::steady_clock::now();
    const AvoiderOutput out = avoider->Command(f.in);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(out);
    evaluations += out.evaluations;
    fallbacks += out.status == engine::SolveStatus::kFallback;
    stopped += out.status == engine::SolveStatus::kStopped;
    const double call_us = std::chrono::duration<double, std::micro>(t1 - t0).count();
    if (us.size() < us.capacity()) us.push_back(call_us);
    if (out.evaluations > 0 && solver_us.size() < solver_us.capacity()) solver_us.push_back(call_us);
    if (++s == episodes[e].size()) s = 0, e = (e + 1) % episodes.size();
  }
  std::sort(us.begin(), us.end());
  const double iterations = static_cast<double>(state.iterations());
  state.counters["p50_us"] = us[us.size() / 2];
  state.counters["p99_us"] = us[us.size() * 99 / 100];
  state.counters["evals"] = static_cast<double>(evaluations) / iterations;
  state.counters["fallback"] = static_cast<double>(fallbacks) / iterations;
  state.counters["stopped"] = static_cast<double>(stopped) / iterations;
  if (!solver_us.empty()) {  // what a solve costs when one runs (for mpc: Ipopt, not a held plan or a shortcut)
    std::sort(solver_us.begin(), solver_us.end());
    state.counters["solver_p50_us"] = solver_us[solver_us.size() / 2];
    state.counters["solver_p99_us"] = solver_us[solver_us.size() * 99 / 100];
    state.counters["solver_share"] = static_cast<double>(solver_us.size()) / static_cast<double>(us.size());
  }
}

const bool kRegistered = [] {
  for (const std::string& name : AvoiderNames()) {
    if (name == "none") continue;
    benchmark::RegisterBenchmark(("BM_Avoider/" + name).c_str(), BM_Avoider, name)
        ->Arg(1)->Arg(2)->Arg(5)->Arg(10)->Unit(benchmark::kMicrosecond);
  }
  return true;
}();

}  // namespace
}  // namespace saa::avoiders

BENCHMARK_MAIN();
