// Simulation::Step must not touch the heap (STYLE: hot loops). This binary replaces the global
// operator new to count allocations while a flight with objects and saturating turns runs.

#include <vector>

#include <gtest/gtest.h>

#include "engine/simulation.h"
#include "testing/counting_new.h"
#include "testing/flight.h"

namespace saa::engine {
namespace {

TEST(AllocationFree, StepDoesNotAllocate) {
  Config c = saa::testing::Reversal(AttitudeFrame::kDesiredYaw, 6.0);
  c.scenario.objects = Config{}.scenario.objects;
  Simulation sim(c);
  const long before = saa::testing::Allocations();
  while (!sim.done()) sim.Step();
  EXPECT_EQ(saa::testing::Allocations() - before, 0);
  EXPECT_GT(sim.step_index(), 5000);
}

TEST(AllocationFree, CounterSeesAllocations) {
  const long before = saa::testing::Allocations();
  // Through a volatile pointer, so that the compiler cannot elide the new/delete pair.
  std::vector<int>* volatile v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(saa::testing::Allocations() - before, 2);
}

}  // namespace
}  // namespace saa::engine
