// The memoryless baselines must keep Simulation::Step free of heap allocation in AVOID too. This
// binary replaces the global operator new to count allocations. (guidance and mpc call NLopt and
// Ipopt, which allocate inside their solves: documented, not tested here.)

#include <gtest/gtest.h>

#include "avoiders/avoider.h"
#include "engine/simulation.h"
#include "testing/counting_new.h"

namespace saa::avoiders {
namespace {

class AllocationFree : public ::testing::TestWithParam<std::string> {};

TEST_P(AllocationFree, StepsInAvoidDoNotAllocate) {
  engine::Config c;  // the paper's scenario, LIDAR perception
  c.avoider.name = GetParam();
  const auto a = MakeAvoider(GetParam(), c);
  engine::Simulation sim(c, a.get());
  const std::int64_t last = static_cast<std::int64_t>(c.scenario.duration_s / c.sim.dt_s) - 1;
  const long before = saa::testing::Allocations();
  while (sim.step_index() < last) sim.Step();  // the final step copies the solver statuses out
  EXPECT_EQ(saa::testing::Allocations() - before, 0);
  EXPECT_GT(sim.metrics().avoidance.solves, 100);  // it really flew in AVOID
}

INSTANTIATE_TEST_SUITE_P(Baselines, AllocationFree, ::testing::Values("field", "velocity_limit", "vo"),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace
}  // namespace saa::avoiders
