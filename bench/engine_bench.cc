// Microbenchmarks of the engine's hot path. Inputs are built outside the timed loops.

#include <benchmark/benchmark.h>

#include "engine/controller.h"
#include "engine/mixer.h"
#include "engine/simulation.h"
#include "engine/vehicle.h"

namespace saa::engine {
namespace {

StateVector Cruising() {
  StateVector x = StateVector::Zero();
  x[state::kZ] = -2.0;
  x[state::kVx] = 1.2;
  x[state::kVy] = 0.4;
  x[state::kRoll] = 0.05;
  x[state::kPitch] = -0.08;
  x[state::kYaw] = 0.3;
  x[state::kYawRate] = 0.2;
  return x;
}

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
