// Simulation::Step must not touch the heap (STYLE: hot loops). This binary replaces the global
// operator new to count allocations while a flight with objects and saturating turns runs.

#include <atomic>
#include <cstdlib>
#include <new>

#include <gtest/gtest.h>

#include "engine/simulation.h"
#include "testing/flight.h"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// GCC sees free() on memory from "operator new"; here both are ours and use malloc/free.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace saa::engine {
namespace {

TEST(AllocationFree, StepDoesNotAllocate) {
  Config c = saa::testing::Reversal(AttitudeFrame::kDesiredYaw, 6.0);
  c.scenario.objects = Config{}.scenario.objects;
  Simulation sim(c);
  const long before = g_allocations.load();
  while (!sim.done()) sim.Step();
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_GT(sim.step_index(), 5000);
}

TEST(AllocationFree, CounterSeesAllocations) {
  const long before = g_allocations.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(g_allocations.load() - before, 2);
}

}  // namespace
}  // namespace saa::engine
