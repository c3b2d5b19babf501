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

void ExpectOnlyTheFailuresByDesign(const std::string& name, const CheckOptions& options) {
  const Conformance c = CheckAvoider(name, {}, options);
  ASSERT_EQ(c.properties.size(), 10u);
  const auto it = kExpectedFailures.find(name);
  const std::set<std::string> expected = it == kExpectedFailures.end() ? std::set<std::string>{} : it->second;
  for (const PropertyVerdict& p : c.properties) {
    EXPECT_EQ(p.pass, !expected.count(p.property)) << "seed " << options.seed << ", " << p.property << ": " << p.detail;
  }
}

TEST_P(AvoiderContract, KeepsEveryPropertyButThoseItFailsByDesign) { ExpectOnlyTheFailuresByDesign(GetParam(), {}); }

// Random inputs on more seeds: a built-in that passes by luck on one would fail here.
class AvoiderContractStatistical : public AvoiderContract {};
TEST_P(AvoiderContractStatistical, KeepsThemOnManySeeds) {
  const int seeds = GetParam() == "mpc" ? 2 : 10;  // mpc: half a minute a seed
  for (int s = 2; s < 2 + seeds; ++s) {
    CheckOptions options;
    options.seed = static_cast<std::uint64_t>(s);
    ExpectOnlyTheFailuresByDesign(GetParam(), options);
  }
}
INSTANTIATE_TEST_SUITE_P(Registry, AvoiderContractStatistical, ::testing::ValuesIn(AvoiderNames()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

INSTANTIATE_TEST_SUITE_P(Registry, AvoiderContract, ::testing::ValuesIn(AvoiderNames()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace
}  // namespace saa::avoiders
