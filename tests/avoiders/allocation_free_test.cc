// The memoryless baselines must keep Simulation::Step free of heap allocation in AVOID too. This
// binary replaces the global operator new to count allocations. (guidance and mpc call NLopt and
// Ipopt, which allocate inside their solves: documented, not tested here.)

#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "avoiders/avoider.h"
#include "engine/simulation.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace saa::avoiders {
namespace {

class AllocationFree : public ::testing::TestWithParam<std::string> {};

TEST_P(AllocationFree, StepsInAvoidDoNotAllocate) {
  engine::Config c;  // the paper's scenario, LIDAR perception
  c.avoider.name = GetParam();
  const auto a = MakeAvoider(GetParam(), c);
  engine::Simulation sim(c, a.get());
  const std::int64_t last = static_cast<std::int64_t>(c.scenario.duration_s / c.sim.dt_s) - 1;
  const long before = g_allocations.load();
  while (sim.step_index() < last) sim.Step();  // the final step copies the solver statuses out
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(sim.metrics().avoidance.solves, 100);  // it really flew in AVOID
}

INSTANTIATE_TEST_SUITE_P(Baselines, AllocationFree, ::testing::Values("field", "velocity_limit", "vo"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace
}  // namespace saa::avoiders
