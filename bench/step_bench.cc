// The per-step objects the simulation holds (built once per encounter) and calls every 1 ms
// step: the same kernels as engine_bench's free functions, without rebuilding the per-vehicle
// constants on each call.

#include <array>
#include <cmath>

#include <benchmark/benchmark.h>

#include "bench/states.h"
#include "engine/controller.h"
#include "engine/mixer.h"
#include "engine/vehicle.h"
#include "engine/world.h"

namespace saa::engine {
namespace {

void BM_DynamicsStep(benchmark::State& state) {
  const Dynamics dynamics{VehicleParams{}};
  const RotorSpeeds w = Rotors();
  StateVector x = Cruising();
  std::int64_t i = 0;
  for (auto _ : state) {
    x = dynamics.Step(x, w, 1e-3);
    benchmark::DoNotOptimize(x);
    if (++i % 1000 == 0) x = Cruising();
  }
}
BENCHMARK(BM_DynamicsStep);

void BM_MixerAllocate(benchmark::State& state) {
  const VehicleParams p;
  const Mixer mixer(p);
  const std::array<Inputs, 16> demands = MixerDemands();
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(mixer.Allocate(demands[i++ % demands.size()]));
}
BENCHMARK(BM_MixerAllocate);

void BM_AttitudeControllerUpdate(benchmark::State& state) {
  const VehicleParams p;
  const AttitudeController attitude(ControlConfig{}, p);
  const StateVector x = Cruising();
  AttitudeSetpoint sp{0.02, -0.03, 0.35, p.mass_kg * p.gravity_mps2};
  for (auto _ : state) {
    const Inputs u = attitude.Update(x, sp);
    benchmark::DoNotOptimize(u);
    sp.roll_rad += 1e-12 * u[1];
  }
}
BENCHMARK(BM_AttitudeControllerUpdate);

void BM_ObjectPath(benchmark::State& state) {
  const ObjectConfig o = BenchObject(state.range(0) == 1);
  const ObjectPath path(o);
  double t = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(path.At(t));
    t += 1e-3;
  }
}
BENCHMARK(BM_ObjectPath)->Arg(0)->Arg(1);

}  // namespace
}  // namespace saa::engine

BENCHMARK_MAIN();
