// Trigonometry on the integrator's path (engine/trig.h): libm's sincos against FastSinCos, and
// the angle-addition update RK4's inner stages use on the small increments those stages see.

#include <array>
#include <cmath>

#include <benchmark/benchmark.h>

#include "engine/trig.h"

namespace saa::engine {
namespace {

std::array<double, 16> Angles() {
  std::array<double, 16> a;
  for (int i = 0; i < 16; ++i) a[static_cast<std::size_t>(i)] = 3.0 * std::sin(1.3 * i);
  return a;
}

void BM_SinCosLibm(benchmark::State& state) {
  const std::array<double, 16> a = Angles();
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(SinCosOf(a[i++ % a.size()] + 1e-3));
}
BENCHMARK(BM_SinCosLibm);

void BM_FastSinCos(benchmark::State& state) {
  const std::array<double, 16> a = Angles();
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(FastSinCos(a[i++ % a.size()] + 1e-3));
}
BENCHMARK(BM_FastSinCos);

void BM_SinCosOfSum(benchmark::State& state) {
  const std::array<double, 16> a = Angles();
  std::array<SinCos, 16> base;
  for (std::size_t j = 0; j < a.size(); ++j) base[j] = SinCosOf(a[j]);
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t j = i++ % a.size();
    benchmark::DoNotOptimize(SinCosOfSum(base[j], a[j], 1e-4 * a[(j + 5) % a.size()]));
  }
}
BENCHMARK(BM_SinCosOfSum);

}  // namespace
}  // namespace saa::engine

BENCHMARK_MAIN();
