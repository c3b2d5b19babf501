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

// Rk4Lanes for as many vehicles as T has lanes, each from its own state as a simulation holds
// it: the states gathered into lanes, one step, the results scattered back. Items: vehicle-steps.
template <typename T>
void BM_Rk4Lanes(benchmark::State& state) {
  constexpr int kWidth = kLaneCount<T>;
  const Dynamics dynamics{VehicleParams{}};
  VehicleConstants<T> c;
  for (int k = 0; k < kWidth; ++k) SetLane(c, k, dynamics.constants());
  const RotorSpeeds w = Rotors();
  const Inputs u = InputsFromRotorSpeeds(VehicleParams{}, w);
  std::array<StateVector, kWidth> x;
  const auto reset = [&] {
    for (int k = 0; k < kWidth; ++k) x[k] = Cruising(), x[k][state::kRoll] += 0.01 * k;
  };
  reset();
  std::int64_t i = 0;
  for (auto _ : state) {
    StepLanes<T> lanes;
    for (int k = 0; k < kWidth; ++k) {
      StepLanes<double> one;
      dynamics.Load(x[k], w, u, Eigen::Vector3d::Zero(), one);
      SetLane(lanes, k, one);
    }
    Rk4Lanes(c, lanes, T{} + 1e-3);
    for (int k = 0; k < kWidth; ++k) {
      for (int j = 0; j < 12; ++j) x[k][j] = GetLane(lanes.next[j], k);
    }
    benchmark::DoNotOptimize(x);
    if (++i % 1000 == 0) reset();
  }
  state.SetItemsProcessed(state.iterations() * kWidth);
}
BENCHMARK(BM_Rk4Lanes<double>)->Name("BM_Rk4Lanes/1");
BENCHMARK(BM_Rk4Lanes<Double2>)->Name("BM_Rk4Lanes/2");
#if defined(__AVX__)
BENCHMARK(BM_Rk4Lanes<Double4>)->Name("BM_Rk4Lanes/4");
#endif

void BM_MixerAllocate(benchmark::State& state) {
  const VehicleParams p;
  const Mixer mixer(p);
  const std::array<Inputs, 16> demands = MixerDemands();
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(mixer.Allocate(demands[i++ % demands.size()]));
}
BENCHMARK(BM_MixerAllocate);

// AllocateLanes for as many vehicles as T has lanes, the demands set lane by lane and the
// allocations read back as the lockstep does. Items: vehicle-allocations.
template <typename T>
void BM_AllocateLanes(benchmark::State& state) {
  constexpr int kWidth = kLaneCount<T>;
  const VehicleParams p;
  const Mixer mixer(p);
  MixerConstants<T> c;
  for (int k = 0; k < kWidth; ++k) SetLane(c, k, mixer.constants());
  const std::array<Inputs, 16> demands = MixerDemands();
  std::size_t i = 0;
  for (auto _ : state) {
    AllocationLanes<T> a;
    for (int k = 0; k < kWidth; ++k) {
      const Inputs& d = demands[(i + static_cast<std::size_t>(k)) % demands.size()];
      for (int j = 0; j < 4; ++j) SetLane(a.demanded[j], k, d[j]);
    }
    ++i;
    AllocateLanes(c, a);
    double sum = 0.0;
    for (int k = 0; k < kWidth; ++k) sum += GetLane(a.rotor_speeds[0], k) + GetLane(a.applied[3], k) + LaneSet(a.yaw_reduced, k);
    benchmark::DoNotOptimize(sum);
  }
  state.SetItemsProcessed(state.iterations() * kWidth);
}
BENCHMARK(BM_AllocateLanes<double>)->Name("BM_AllocateLanes/1");
BENCHMARK(BM_AllocateLanes<Double2>)->Name("BM_AllocateLanes/2");
#if defined(__AVX__)
BENCHMARK(BM_AllocateLanes<Double4>)->Name("BM_AllocateLanes/4");
#endif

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

// Attitude control, mixer and RK4 for kChains independent vehicles, step by step in turn. With
// two, the processor may overlap one vehicle's step with the other's: how much faster two per
// step are than one says how far the step waits on latency (which flying encounters side by
// side would hide) rather than on the number of operations.
template <int kChains>
void BM_ControlStepChains(benchmark::State& state) {
  const VehicleParams p;
  const ControlConfig c;
  const Dynamics dynamics{p};
  const Mixer mixer(p);
  const AttitudeController attitude(c, p);
  VelocityController velocity(c, p);
  std::array<StateVector, kChains> x;
  for (int k = 0; k < kChains; ++k) x[k] = Cruising(), x[k][state::kX] += k;
  const AttitudeSetpoint sp = velocity.Update(x[0], {{1.5, 0.0}, -2.0});
  std::int64_t i = 0;
  for (auto _ : state) {
    for (int k = 0; k < kChains; ++k) {
      const Allocation a = mixer.Allocate(attitude.Update(x[k], sp));
      x[k] = dynamics.Step(x[k], a.rotor_speeds_radps, a.applied, 1e-3);
    }
    benchmark::DoNotOptimize(x);
    if (++i % 1000 == 0) {
      for (int k = 0; k < kChains; ++k) x[k] = Cruising(), x[k][state::kX] += k;
    }
  }
  state.SetItemsProcessed(state.iterations() * kChains);  // vehicle-steps
}
BENCHMARK(BM_ControlStepChains<1>);
BENCHMARK(BM_ControlStepChains<2>);

}  // namespace
}  // namespace saa::engine

BENCHMARK_MAIN();
