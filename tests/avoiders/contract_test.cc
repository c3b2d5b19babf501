// The contract every registered avoider keeps (OMPL-style: one suite over the whole registry),
// by the same check `saa check-avoider` runs (avoiders/conformance.h).

#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>

#include "avoiders/avoider.h"
#include "avoiders/conformance.h"

namespace saa::avoiders {
namespace {

// What a built-in avoider fails, and why that is right.
const std::map<std::string, std::set<std::string>> kExpectedFailures = {
    // The pilot alone: its command may exceed r_max, never changes, and collides.
    {"none", {"bounded", "reacts", "head_on", "paper_scenario"}},
    // Limits only the UAV's own motion towards range returns: an object that keeps coming hits
    // it (README, docs/avoiders.md). With ground-truth perception it has no returns at all.
    {"velocity_limit", {"head_on", "paper_scenario"}},
};

class AvoiderContract : public ::testing::TestWithParam<std::string> {};

TEST_P(AvoiderContract, KeepsEveryPropertyButThoseItFailsByDesign) {
  const Conformance c = CheckAvoider(GetParam());
  ASSERT_EQ(c.properties.size(), 10u);
  const auto it = kExpectedFailures.find(GetParam());
  const std::set<std::string> expected = it == kExpectedFailures.end() ? std::set<std::string>{} : it->second;
  for (const PropertyVerdict& p : c.properties) {
    EXPECT_EQ(p.pass, !expected.count(p.property)) << p.property << ": " << p.detail;
  }
}

INSTANTIATE_TEST_SUITE_P(Registry, AvoiderContract, ::testing::ValuesIn(AvoiderNames()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace
}  // namespace saa::avoiders
