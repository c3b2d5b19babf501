// Microbenchmarks of the engine's hot path, kernel by kernel and as a whole. Inputs are built
// outside the timed loops.

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include <benchmark/benchmark.h>

#include "bench/states.h"
#include "engine/angles.h"
#include "engine/controller.h"
#include "engine/detection.h"
#include "engine/mixer.h"
#include "engine/simulation.h"
#include "engine/vehicle.h"
#include "engine/world.h"

namespace saa::engine {
namespace {

// --- The per-step kernels, one benchmark each, through the free functions (which an older
// tree has too: docs/performance.md compares trees with this file). Each loop feeds its output
// back or cycles through precomputed inputs, so nothing is hoisted out of it.

// Eq. 4 once: what the textbook RK4 evaluates four times per step.
void BM_Derivative(benchmark::State& state) {
  const VehicleParams p;
  const RotorSpeeds w = Rotors();
  StateVector x = Cruising();
  for (auto _ : state) {
    const StateVector dx = Derivative(p, x, w);
    benchmark::DoNotOptimize(dx);
    x[state::kYaw] += 1e-9 * dx[state::kYaw];  // a dependency, so calls do not overlap freely
  }
}
BENCHMARK(BM_Derivative);

// One RK4 step of 1 ms with the rotor speeds held.
void BM_Rk4Step(benchmark::State& state) {
  const VehicleParams p;
  const RotorSpeeds w = Rotors();
  StateVector x = Cruising();
  std::int64_t i = 0;
  for (auto _ : state) {
    x = Rk4Step(p, x, w, 1e-3);
    benchmark::DoNotOptimize(x);
    if (++i % 1000 == 0) x = Cruising();  // stay near the cruise state
  }
}
BENCHMARK(BM_Rk4Step);

// The mixer on the attitude loop's demands around hover: 16 cycled demands, some saturating yaw.
void BM_Allocate(benchmark::State& state) {
  const VehicleParams p;
  const std::array<Inputs, 16> demands = MixerDemands();
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(Allocate(p, demands[i++ % demands.size()]));
}
BENCHMARK(BM_Allocate);

// The attitude loop (Eq. 7–8), with its yaw-error wrap, once per step.
void BM_AttitudeControl(benchmark::State& state) {
  const VehicleParams p;
  const ControlConfig c;
  const StateVector x = Cruising();
  AttitudeSetpoint sp{0.02, -0.03, 0.35, p.mass_kg * p.gravity_mps2};
  for (auto _ : state) {
    const Inputs u = AttitudeControl(c, p, x, sp);
    benchmark::DoNotOptimize(u);
    sp.roll_rad += 1e-12 * u[1];
  }
}
BENCHMARK(BM_AttitudeControl);

// WrapAngle on yaw errors, which are almost always already within (−π, π].
void BM_WrapAngle(benchmark::State& state) {
  std::array<double, 16> angles;
  for (int i = 0; i < 16; ++i) angles[static_cast<std::size_t>(i)] = (i == 15 ? 7.0 : 0.4) * std::sin(1.7 * i);
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(WrapAngle(angles[i++ % angles.size()]));
}
BENCHMARK(BM_WrapAngle);

// Ground truth of an object at one instant: straight (the common case) and turning while
// accelerating (complex exponential).
void BM_ObjectAt(benchmark::State& state) {
  const ObjectConfig o = BenchObject(state.range(0) == 1);
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(ObjectAt(o, t));
    t += 1e-3;
  }
}
BENCHMARK(BM_ObjectAt)->Arg(0)->Arg(1);

// A circle fit to one LIDAR cluster: n points on a 0.8 m arc seen from 10 m, with 1 cm noise.
void BM_FitCircle(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < n; ++i) {
    const double a = std::numbers::pi + 1.2 * (i / (n - 1.0) - 0.5);
    const double noise = 0.01 * std::sin(12.9898 * i + 78.233);
    pts.emplace_back(10.0 + (0.8 + noise) * std::cos(a), 2.0 + (0.8 + noise) * std::sin(a));
  }
  CircleFit fit;
  for (auto _ : state) {
    benchmark::DoNotOptimize(FitCircle(pts.data(), n, 0.01, fit));
    benchmark::DoNotOptimize(fit);
  }
}
BENCHMARK(BM_FitCircle)->Arg(8)->Arg(30)->Arg(100);

// --- The simulation's loop as it runs.


// One 1 ms dynamics step: attitude control, mixer and RK4 (the per-step work at default rates;
// the velocity loop adds one update every fifth step).
void BM_DynamicsAndControlStep(benchmark::State& state) {
  const VehicleParams p;
  const ControlConfig c;
  VelocityController velocity(c, p);
  StateVector x = Cruising();
  const AttitudeSetpoint sp = velocity.Update(x, {{1.5, 0.0}, -2.0});
  for (auto _ : state) {
    const Allocation a = Allocate(p, AttitudeControl(c, p, x, sp));
    x = Rk4Step(p, x, a.rotor_speeds_radps, 1e-3);
    benchmark::DoNotOptimize(x);
    if (x[state::kX] > 1e3) x = Cruising();  // stay in a representative regime
  }
}
BENCHMARK(BM_DynamicsAndControlStep);

void BM_VelocityLoopUpdate(benchmark::State& state) {
  const VehicleParams p;
  const ControlConfig c;
  VelocityController velocity(c, p);
  const StateVector x = Cruising();
  for (auto _ : state) benchmark::DoNotOptimize(velocity.Update(x, {{1.5, 0.5}, -2.0}));
}
BENCHMARK(BM_VelocityLoopUpdate);

// Simulation::Step with the paper's two objects: everything one simulated millisecond costs.
void BM_SimulationStep(benchmark::State& state) {
  Config c;
  c.scenario.duration_s = 1e6;
  Simulation sim(c);
  for (auto _ : state) {
    sim.Step();
    benchmark::DoNotOptimize(sim.state());
  }
}
BENCHMARK(BM_SimulationStep);

// A whole 30 s replay of the paper scenario (30 000 steps), for the real-time factor.
void BM_PaperScenarioReplay(benchmark::State& state) {
  const Config c;
  for (auto _ : state) {
    Simulation sim(c);
    sim.Run();
    benchmark::DoNotOptimize(sim.metrics().min_rd_m);
  }
  state.counters["real_time_factor"] =
      benchmark::Counter(c.scenario.duration_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_PaperScenarioReplay)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace saa::engine

BENCHMARK_MAIN();
