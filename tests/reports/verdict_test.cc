#include "reports/verdict.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/config.h"
#include "reports/statistics.h"

namespace saa::reports {
namespace {

// A document as a reader gets it from a file: its counts unsigned.
nlohmann::json AsRead(const nlohmann::json& j) { return nlohmann::json::parse(j.dump()); }

// A report of `runs` flights of one campaign's encounters [0, runs), with these avoiders'
// collided encounters; the last `errors` encounters raised an error (failed runs).
nlohmann::json CampaignJson(std::uint64_t runs, const std::vector<std::pair<std::string, std::vector<std::uint64_t>>>& avoiders,
                            std::uint64_t errors = 0) {
  nlohmann::json j = {{"schema", "saa.report"}, {"version", 1},       {"campaign_hash", "0123456789abcdef"}, {"seed", 1},
                      {"first_encounter", 0},   {"encounters", runs}, {"covered_ranges", {{0, runs}}}};
  std::vector<std::uint64_t> failed;
  for (std::uint64_t k = runs - errors; k < runs; ++k) failed.push_back(k);
  for (const auto& [name, collided] : avoiders) {
    j["avoiders"][name] = {
        {"runs", runs},          {"errors", errors},           {"collisions", collided.size()}, {"collided_encounters", collided},
        {"failed_runs", errors}, {"failed_encounters", failed}};
  }
  return AsRead(j);
}

// A ce estimate of guidance, p = 1e-4 with bound 3e-4 over 5 000 runs, reliable unless it warns.
nlohmann::json EstimateJson(const std::vector<std::string>& warnings) {
  return {{"schema", "saa.estimate"}, {"version", 1},    {"avoider", "guidance"},           {"method", "ce"},
          {"p", 1e-4},                {"upper95", 3e-4}, {"runs", 5000},                    {"reliable", warnings.empty()},
          {"warnings", warnings}};
}

// log of n choose i.
double LogChoose(int n, int i) { return std::lgamma(n + 1.0) - std::lgamma(i + 1.0) - std::lgamma(n - i + 1.0); }

// P(X >= k) for X ~ Bin(n, 1/2), summed term by term.
double UpperTail(int k, int n) {
  double p = 0.0;
  for (int i = k; i <= n; ++i) p += std::exp(LogChoose(n, i) - n * std::log(2.0));
  return p;
}

// The largest p with P(X <= k | n, p) >= 1 - confidence, by bisection on the binomial CDF.
double BruteForceUpper(int k, int n, double confidence) {
  const auto cdf = [&](double p) {
    double s = 0.0;
    for (int i = 0; i <= k; ++i) s += std::exp(LogChoose(n, i) + i * std::log(p) + (n - i) * std::log1p(-p));
    return s;
  };
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) >= 1.0 - confidence ? lo : hi) = mid;
  }
  return lo;
}

TEST(Gate, ACampaignPassesExactlyWhenItsClopperPearsonBoundIsAtMostTheLimit) {
  // 3 collisions and 5 errored runs in 205: the errors count against the avoider, as
  // collisions, never out of the denominator (that would make the bound 3 in 200).
  const CampaignReport r = ParseCampaignReport(CampaignJson(205, {{"guidance", {4, 9, 100}}}, 5), "r.json");
  const double bound = BruteForceUpper(8, 205, 0.95);
  EXPECT_NEAR(ClopperPearsonUpper(8, 205, 0.95), bound, 1e-9);
  EXPECT_GT(bound, BruteForceUpper(3, 200, 0.95));
  EXPECT_TRUE(GateCampaign(r, "guidance", bound + 1e-6, 0.95).pass);
  const Verdict fail = GateCampaign(r, "guidance", bound - 1e-6, 0.95);
  EXPECT_FALSE(fail.pass);
  EXPECT_EQ(fail.line.rfind("gate FAIL: guidance: 3 collision(s) (and 5 diverged or failed run(s), counted as collisions) in 205 "
                            "runs, one-sided 95% upper bound",
                            0),
            0u)
      << fail.line;
  // A higher confidence asks for a higher bound.
  EXPECT_FALSE(GateCampaign(r, "guidance", bound + 1e-6, 0.99).pass);
  try {
    GateCampaign(r, "vo", 0.1, 0.95);
    FAIL() << "gated an avoider the report does not have";
  } catch (const engine::InputError& e) {
    EXPECT_STREQ(e.what(), "r.json: no avoider \"vo\" in the report (it has guidance)");
  }
}

TEST(Gate, AnEstimatePassesOnItsNinetyFivePercentBoundAndOnlyWithAnEstimate) {
  nlohmann::json j = EstimateJson({});
  const EstimateReport e = ParseEstimateReport(AsRead(j), "e.json");
  EXPECT_EQ(e.method, sampler::EstimateMethod::kCe);
  EXPECT_TRUE(GateEstimate(e, "guidance", 3e-4, 0.95).pass);
  EXPECT_FALSE(GateEstimate(e, "guidance", 2.9e-4, 0.95).pass);
  EXPECT_THROW(GateEstimate(e, "guidance", 1.0, 0.99), engine::InputError);
  EXPECT_THROW(GateEstimate(e, "vo", 1.0, 0.95), engine::InputError);
  j["p"] = nullptr;  // no estimate could be made: never a pass, whatever the bound
  EXPECT_FALSE(GateEstimate(ParseEstimateReport(AsRead(j), "e.json"), "guidance", 1.0, 0.95).pass);
  j["method"] = "is";
  try {
    ParseEstimateReport(AsRead(j), "e.json");
    FAIL() << "read an unknown method";
  } catch (const engine::InputError& error) {
    EXPECT_NE(std::string(error.what()).find("e.json: /method: \"is\" is not an estimate method; valid: mc, ce, ams"),
              std::string::npos)
        << error.what();
  }
}

TEST(Gate, AnEstimateItsReportDistrustsFailsUnlessTheUserAcceptsIt) {
  nlohmann::json j = EstimateJson({"unreliable importance sampling: ESS 3", "other"});
  const EstimateReport e = ParseEstimateReport(AsRead(j), "e.json");
  const Verdict refused = GateEstimate(e, "guidance", 1e-3, 0.95);
  EXPECT_FALSE(refused.pass) << "a bound the estimate itself distrusts lets nothing through";
  EXPECT_NE(refused.line.find("gate FAIL"), std::string::npos) << refused.line;
  EXPECT_NE(refused.line.find("unreliable importance sampling: ESS 3 (and 1 more)"), std::string::npos) << refused.line;
  const Verdict accepted = GateEstimate(e, "guidance", 1e-3, 0.95, true);
  EXPECT_TRUE(accepted.pass);
  EXPECT_NE(accepted.line.find("passed although the estimate warns (--accept-unreliable): unreliable importance sampling"),
            std::string::npos)
      << accepted.line;
  EXPECT_FALSE(GateEstimate(e, "guidance", 2e-4, 0.95, true).pass) << "accepting a warning does not lift the bound";
  // reliable and warnings must agree: a report that says both is damaged, not trusted.
  j["reliable"] = true;
  EXPECT_THROW(ParseEstimateReport(AsRead(j), "e.json"), engine::InputError);
  j["reliable"] = false, j["warnings"] = nlohmann::json::array();
  EXPECT_THROW(ParseEstimateReport(AsRead(j), "e.json"), engine::InputError);
  // --accept-unreliable means nothing for a campaign report: refused, not ignored.
  EXPECT_THROW(
      Gate(AnyReport(ParseCampaignReport(CampaignJson(100, {{"guidance", {1}}}), "r.json")), "guidance", 0.5, 0.95, true),
      engine::InputError);
}

TEST(Compare, TheSameEncountersArePairedAndTestedByExactMcNemarOnTheDiscordantOnes) {
  // BASE collides in 0..9; NEW in 8..11 and 40: 8 encounters only in BASE, 3 only in NEW.
  const CampaignReport base = ParseCampaignReport(CampaignJson(100, {{"guidance", {0, 1, 2, 3, 4, 5, 6, 7, 8, 9}}}), "base.json");
  const CampaignReport fresh = ParseCampaignReport(CampaignJson(100, {{"guidance", {40, 11, 10, 9, 8}}}), "new.json");
  const Comparison c = CompareCollisions(base, base.Avoider("guidance"), fresh, fresh.Avoider("guidance"));
  ASSERT_TRUE(c.paired);
  EXPECT_EQ(c.only_base, 8u);
  EXPECT_EQ(c.only_new, 3u);
  EXPECT_NEAR(c.p_worse, UpperTail(3, 11), 1e-12);   // NEW worse: at least 3 of the 11 go its way
  EXPECT_NEAR(c.p_better, UpperTail(8, 11), 1e-12);  // NEW better: at least 8 of the 11
  EXPECT_TRUE(Compare(base, fresh, "guidance", "", 0.05, false).pass);
  // 8 against 3 is not significant at 5 %: requiring better fails.
  const Verdict v = Compare(base, fresh, "guidance", "", 0.05, true);
  EXPECT_FALSE(v.pass);
  EXPECT_NE(v.line.find("paired, exact McNemar: 8 encounter(s) collide only in BASE, 3 only in NEW"), std::string::npos)
      << v.line;
  // Swapped, NEW is the worse one, and fails once alpha exceeds its p-value.
  EXPECT_FALSE(Compare(fresh, base, "guidance", "", UpperTail(8, 11) + 1e-9, false).pass);
  EXPECT_TRUE(Compare(fresh, base, "guidance", "", UpperTail(8, 11) - 1e-9, false).pass);
}

TEST(Compare, AFailedRunCountsAsACollisionInThePairing) {
  // BASE collides in 0..4; NEW in 0..1, and its runs of encounters 98, 99 errored: 3 encounters
  // count only in BASE, 2 (the failed ones) only in NEW.
  const CampaignReport base = ParseCampaignReport(CampaignJson(100, {{"guidance", {0, 1, 2, 3, 4}}}), "base.json");
  const CampaignReport fresh = ParseCampaignReport(CampaignJson(100, {{"guidance", {0, 1}}}, 2), "new.json");
  EXPECT_EQ(fresh.Avoider("guidance").CountedEncounters(), (std::vector<std::uint64_t>{0, 1, 98, 99}));
  const Comparison c = CompareCollisions(base, base.Avoider("guidance"), fresh, fresh.Avoider("guidance"));
  ASSERT_TRUE(c.paired);
  EXPECT_EQ(c.only_base, 3u);
  EXPECT_EQ(c.only_new, 2u);
}

TEST(Compare, OtherEncountersAreComparedUnpairedByTwoProportions) {
  const CampaignReport base = ParseCampaignReport(CampaignJson(100, {{"guidance", {1, 2, 3, 4, 5}}}), "base.json");
  nlohmann::json other = CampaignJson(100, {{"vo", {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15}}});
  other["covered_ranges"] = {{100, 200}};  // as many encounters, not the same ones
  const CampaignReport fresh = ParseCampaignReport(AsRead(other), "new.json");
  const Comparison c = CompareCollisions(base, base.Avoider("guidance"), fresh, fresh.Avoider("vo"));
  EXPECT_FALSE(c.paired);
  EXPECT_DOUBLE_EQ(c.p_worse, TwoProportionOneSidedP(5, 100, 15, 100));
  const Verdict v = Compare(base, fresh, "vo", "guidance", 0.05, false);
  EXPECT_FALSE(v.pass) << v.line;  // 15 % against 5 % of 100: worse at 5 %
  EXPECT_NE(v.line.find("unpaired, two-proportion z-test: 5/100 vs 15/100"), std::string::npos) << v.line;
}

TEST(Report, CountsThatDisagreeAreRefusedNamingThePointerAndTheRule) {
  const auto error = [](nlohmann::json j) {
    try {
      ParseCampaignReport(AsRead(j), "r.json");
    } catch (const engine::InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  nlohmann::json j = CampaignJson(10, {{"none", {1, 2}}});
  j["avoiders"]["none"]["errors"] = 9;
  EXPECT_EQ(error(j), "r.json: /avoiders/none/collisions: must not exceed runs - errors = 1");
  j = CampaignJson(10, {{"none", {1, 1}}});
  EXPECT_EQ(error(j), "r.json: /avoiders/none/collided_encounters/1: must be a distinct encounter index, in neither list before");
  j = CampaignJson(10, {{"none", {1, 9}}}, 1);  // encounter 9 both collided and failed
  EXPECT_EQ(error(j), "r.json: /avoiders/none/failed_encounters/0: must be a distinct encounter index, in neither list before");
  j = CampaignJson(10, {{"none", {1}}}, 2);
  j["avoiders"]["none"]["failed_runs"] = 1;  // an errored run is always a failed one
  EXPECT_EQ(error(j), "r.json: /avoiders/none/failed_runs: must lie between errors = 2 and runs - collisions = 9");
  j = CampaignJson(10, {{"none", {}}});
  j["covered_ranges"] = {{0, 6}, {4, 10}};
  EXPECT_EQ(error(j), "r.json: /covered_ranges/1: must be a range [lo, hi) that starts after the one before it ends");
  j["covered_ranges"] = {{0, 4}, {4, 10}};  // touching is fine
  EXPECT_EQ(error(j), "accepted");
  j["seed"] = -1;
  EXPECT_EQ(error(j), "r.json: /seed: must be an integer >= 0, not -1");
}

}  // namespace
}  // namespace saa::reports
