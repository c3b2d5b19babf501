#include "sampler/falsify.h"

#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>

#include <gtest/gtest.h>

namespace saa::sampler {
namespace {

// A mixed space with a known global minimum: 6 continuous coordinates and a discrete one of 4
// categories (prior 0.4, 0.3, 0.2, 0.1). The objective is 0 exactly at u = c in the box with
// category 3 (the least likely), 0.5 more for category 1, 1 more otherwise; several shallow
// local minima along the way (the cosine ripples) make it a global problem.
struct Toy {
  Space space{6, {{0.4, 0.3, 0.2, 0.1}}};
  std::vector<double> centre = {0.8, 0.3, 0.65, 0.1, 0.5, 0.9};
  FalsifyObjective Objective() const {
    return [this](const StandardPoint& s, std::uint64_t) {
      double f = 0.0;
      for (std::size_t i = 0; i < centre.size(); ++i) {
        const double u = NormalCdf(s.z[i]), d = u - centre[i];
        f += 4.0 * d * d + 0.1 * (1.0 - std::cos(4.0 * std::numbers::pi * d));
      }
      f += s.d[0] == 3 ? 0.0 : s.d[0] == 1 ? 0.5 : 1.0;
      return FalsifyValue{f, f, 0.0, {f}};
    };
  }
};

TEST(Falsify, EachGlobalMethodFindsTheKnownMinimumAndBeatsRandom) {
  const Toy toy;
  std::map<std::string, double> mean_best;
  for (const char* method : {"crs2", "isres", "mlsl", "random"}) {
    double sum = 0.0;
    const int seeds = 6;
    for (int seed = 0; seed < seeds; ++seed) {
      FalsifyOptions o;
      o.method = FalsifyMethodFromName(method);
      o.budget = 4000;
      o.seed = 10 + static_cast<std::uint64_t>(seed);
      o.starts = 2;
      const FalsifyResult r = Falsify(toy.space, toy.Objective(), o, 2);
      ASSERT_FALSE(r.worst.empty());
      EXPECT_LE(r.runs, o.budget);
      sum += r.worst.front().value.objective / seeds;
      if (std::string(method) != "random") {
        EXPECT_LT(r.worst.front().value.objective, 0.05) << method << " seed " << o.seed;
        EXPECT_EQ(r.worst.front().point.d[0], 3) << method;
      }
    }
    mean_best[method] = sum;
  }
  for (const char* method : {"crs2", "isres", "mlsl"}) EXPECT_LT(mean_best[method], 0.5 * mean_best["random"]) << method;
  std::printf("mean best: crs2 %.4f isres %.4f mlsl %.4f random %.4f\n", mean_best["crs2"], mean_best["isres"],
              mean_best["mlsl"], mean_best["random"]);
}

TEST(Falsify, DirectIsDeterministicAndSearchesTheDiscreteChoice) {
  const Toy toy;
  FalsifyOptions o;
  o.method = FalsifyMethod::kDirect;
  o.budget = 3000;
  const FalsifyResult r = Falsify(toy.space, toy.Objective(), o, 2);
  EXPECT_EQ(r.starts, 1);
  EXPECT_EQ(r.worst.front().point.d[0], 3);
  EXPECT_LT(r.worst.front().value.objective, 0.3);
}

TEST(Falsify, TheSameSeedGivesTheSameResultForAnyThreadCount) {
  const Toy toy;
  for (const char* method : {"crs2", "isres", "mlsl", "random"}) {
    FalsifyOptions o;
    o.method = FalsifyMethodFromName(method);
    o.budget = 600;
    o.starts = 3;
    const FalsifyResult a = Falsify(toy.space, toy.Objective(), o, 1), b = Falsify(toy.space, toy.Objective(), o, 2);
    ASSERT_EQ(a.worst.size(), b.worst.size()) << method;
    for (std::size_t i = 0; i < a.worst.size(); ++i) {
      EXPECT_EQ(a.worst[i].run, b.worst[i].run) << method;
      EXPECT_EQ(a.worst[i].point, b.worst[i].point) << method;
    }
    EXPECT_EQ(a.curve, b.curve) << method;
  }
}

TEST(Falsify, TheCurveIsTheRunningBestAndTheWorstAreSorted) {
  const Toy toy;
  FalsifyOptions o;
  o.budget = 1000;
  o.keep = 7;
  const FalsifyResult r = Falsify(toy.space, toy.Objective(), o, 2);
  ASSERT_EQ(r.worst.size(), 7u);
  for (std::size_t i = 1; i < r.worst.size(); ++i) EXPECT_LE(r.worst[i - 1].value.objective, r.worst[i].value.objective);
  for (std::size_t i = 1; i < r.curve.size(); ++i) EXPECT_LE(r.curve[i], r.curve[i - 1]);
  EXPECT_EQ(r.curve.back(), r.worst.front().value.objective);
}

TEST(Falsify, TheRelaxationSharesTheBoxAmongTheCategoriesThatCanHappen) {
  // Searching: equal shares for the categories of non-zero probability. By the prior: the
  // category whose CDF first exceeds u, so uniform points are draws from p.
  const Space space{1, {{0.4, 0.0, 0.35, 0.25}}};
  std::vector<int> search(4, 0), prior(4, 0);
  for (int i = 0; i < 1200; ++i) {
    const double u = (i + 0.5) / 1200.0;
    search[static_cast<std::size_t>(FromUnitBox(space, {0.5, u}).d[0])]++;
    prior[static_cast<std::size_t>(FromUnitBox(space, {0.5, u}, true).d[0])]++;
  }
  EXPECT_EQ(search, (std::vector<int>{400, 0, 400, 400}));  // probability 0: never
  EXPECT_EQ(prior, (std::vector<int>{480, 0, 420, 300}));
  EXPECT_EQ(FromUnitBox(space, {0.5, 0.0}).z[0], 0.0);
  EXPECT_TRUE(std::isfinite(FromUnitBox(space, {1.0, 1.0}).z[0]));
}

TEST(Falsify, EachMethodHasOneNameAndAnUnknownNameIsRefusedListingThem) {
  for (const FalsifyMethod m :
       {FalsifyMethod::kCrs2, FalsifyMethod::kIsres, FalsifyMethod::kMlsl, FalsifyMethod::kDirect, FalsifyMethod::kRandom}) {
    EXPECT_EQ(FalsifyMethodFromName(ToString(m)), m) << ToString(m);
  }
  try {
    FalsifyMethodFromName("MLSL");
    FAIL() << "an unknown method was taken";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "\"MLSL\" is not a falsification method; valid: crs2, isres, mlsl, direct, random");
  }
  for (const EstimateMethod m : {EstimateMethod::kMc, EstimateMethod::kCe, EstimateMethod::kAms}) {
    EXPECT_EQ(EstimateMethodFromName(ToString(m)), m) << ToString(m);
  }
  EXPECT_THROW(EstimateMethodFromName("splitting"), std::invalid_argument);
}

}  // namespace
}  // namespace saa::sampler
