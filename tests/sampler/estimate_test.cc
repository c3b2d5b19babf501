#include "sampler/estimate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <gtest/gtest.h>

namespace saa::sampler {
namespace {

double UpperTail(double t) { return 0.5 * std::erfc(t / std::sqrt(2.0)); }

// x ~ N(0, I₃) and a category c ~ (0.7, 0.2, 0.1); failure when (z₁ + z₂)/√2 > t_c. The
// projection is a standard normal, so p = Σ π_c P(N(0,1) > t_c) exactly. Coordinate 3 and, for
// c = 0, the whole point are irrelevant in the way unused slots of an encounter are.
struct Toy {
  std::vector<double> thresholds;  // t_c per category
  std::vector<double> prior = {0.7, 0.2, 0.1};
  double Exact() const {
    double p = 0.0;
    for (std::size_t c = 0; c < prior.size(); ++c) p += prior[c] * UpperTail(thresholds[c]);
    return p;
  }
  Problem AsProblem() const {
    Problem problem;
    problem.space.continuous = 3;
    problem.space.discrete = {prior};
    problem.score = [this](const std::vector<StandardPoint>& points, std::uint64_t) {
      std::vector<Evaluation> out;
      for (const StandardPoint& s : points) {
        const double t = thresholds[static_cast<std::size_t>(s.d[0])];
        out.push_back({t - (s.z[0] + s.z[1]) / std::sqrt(2.0), {1, 1, 0, 1}});  // z₃ unused
      }
      return out;
    };
    return problem;
  }
};

// Toys at p ≈ 1e-2, 1e-4 and 1e-6 (the smallest category threshold sets the order).
Toy AtLevel(double p) {
  if (p >= 1e-2) return {{2.9, 2.1, 1.9}};
  if (p >= 1e-4) return {{4.6, 3.9, 3.55}};
  return {{5.6, 5.0, 4.65}};
}

struct Coverage {
  int covered = 0, runs = 0;
  double mean = 0.0, sd = 0.0;
  std::uint64_t mean_runs = 0;
};

Coverage Repeat(const Toy& toy, EstimateOptions o, int seeds) {
  const Problem problem = toy.AsProblem();
  const double exact = toy.Exact();
  std::vector<double> estimates;
  Coverage c;
  for (int s = 0; s < seeds; ++s) {
    o.seed = 1000 + static_cast<std::uint64_t>(s);
    const Estimate e = RunEstimate(problem, o);
    EXPECT_TRUE(std::isfinite(e.p)) << ToString(o.method) << " seed " << o.seed;
    estimates.push_back(e.p);
    c.covered += e.ci_lo <= exact && exact <= e.ci_hi;
    c.mean_runs += e.runs / static_cast<std::uint64_t>(seeds);
    ++c.runs;
  }
  c.mean = std::accumulate(estimates.begin(), estimates.end(), 0.0) / seeds;
  for (double v : estimates) c.sd += (v - c.mean) * (v - c.mean) / (seeds - 1);
  c.sd = std::sqrt(c.sd);
  return c;
}

void ExpectCalibratedAndUnbiased(const std::string& method, double level, int seeds) {
  const Toy toy = AtLevel(level);
  EstimateOptions o;
  o.method = EstimateMethodFromName(method);
  o.relative_error = 0.2;
  o.max_runs = 400000;
  const Coverage c = Repeat(toy, o, seeds);
  const double exact = toy.Exact();
  SCOPED_TRACE(method + " at p = " + std::to_string(exact));
  // A 95 % interval covers at about its nominal rate: at least 80 % of the seeds (binomial
  // tail below 1e-3 for 40 seeds at a true 95 %).
  EXPECT_GE(c.covered, static_cast<int>(std::ceil(0.8 * seeds))) << c.covered << " of " << seeds;
  std::printf("%s p=%.3g: %d of %d covered, mean %.4g (sd %.3g), %llu runs on average\n", method.c_str(), exact, c.covered,
              seeds, c.mean, c.sd, static_cast<unsigned long long>(c.mean_runs));
  // Unbiased within four standard errors of the mean over seeds.
  EXPECT_NEAR(c.mean, exact, 4.0 * c.sd / std::sqrt(seeds)) << "mean " << c.mean << " sd " << c.sd;
  // And cheaper than naive Monte Carlo at the same relative error: 1/(p RE²) runs.
  if (level < 1e-3) {
    EXPECT_LT(static_cast<double>(c.mean_runs), 0.1 * (1.0 - exact) / (exact * 0.04)) << c.mean_runs;
  }
}

TEST(Estimate, CrossEntropyIsCalibratedAndUnbiasedAt1em2) { ExpectCalibratedAndUnbiased("ce", 1e-2, 40); }
TEST(Estimate, CrossEntropyIsCalibratedAndUnbiasedAt1em4) { ExpectCalibratedAndUnbiased("ce", 1e-4, 40); }
TEST(Estimate, CrossEntropyIsCalibratedAndUnbiasedAt1em6) { ExpectCalibratedAndUnbiased("ce", 1e-6, 40); }
TEST(Estimate, SplittingIsCalibratedAndUnbiasedAt1em2) { ExpectCalibratedAndUnbiased("ams", 1e-2, 40); }
TEST(Estimate, SplittingIsCalibratedAndUnbiasedAt1em4) { ExpectCalibratedAndUnbiased("ams", 1e-4, 40); }
TEST(Estimate, SplittingIsCalibratedAndUnbiasedAt1em6) { ExpectCalibratedAndUnbiased("ams", 1e-6, 40); }
TEST(Estimate, MonteCarloIsCalibratedAt1em2) { ExpectCalibratedAndUnbiased("mc", 1e-2, 40); }

// Two failure modes and 40 coordinates that do not matter, as in an encounter where any of
// several objects can cause the collision: failure when z₁ > t or z₂ > t, so
// p = 1 − (1 − P(N > t))². The product proposal must move both coordinates, and the
// screening keeps the 40 others at the prior, and the estimate unbiased and its interval honest.
TEST(Estimate, EstimatesStayCalibratedWithTwoFailureModesAndIrrelevantCoordinates) {
  const double t = 3.1, q = UpperTail(t), exact = 1.0 - (1.0 - q) * (1.0 - q);
  Problem problem;
  problem.space.continuous = 42;
  problem.score = [t](const std::vector<StandardPoint>& points, std::uint64_t) {
    std::vector<Evaluation> out;
    for (const StandardPoint& s : points) out.push_back({t - std::max(s.z[0], s.z[1]), {}});
    return out;
  };
  for (const char* method : {"ce", "ams"}) {
    int covered = 0;
    double mean = 0.0;
    const int seeds = 30;
    for (int seed = 0; seed < seeds; ++seed) {
      EstimateOptions o;
      o.method = EstimateMethodFromName(method);
      o.seed = 500 + static_cast<std::uint64_t>(seed);
      o.max_runs = 100000;
      const Estimate e = RunEstimate(problem, o);
      covered += e.ci_lo <= exact && exact <= e.ci_hi;
      mean += e.p / seeds;
    }
    std::printf("%s, two modes, p=%.3g: %d of %d covered, mean %.4g\n", method, exact, covered, seeds, mean);
    EXPECT_GE(covered, 24) << method;
    EXPECT_NEAR(mean, exact, 0.15 * exact) << method;
  }
}

TEST(Estimate, MonteCarloStopsAtTheTargetRelativeError) {
  const Toy toy = AtLevel(1e-2);
  EstimateOptions o;
  o.relative_error = 0.1;
  o.max_runs = 1000000;
  const Estimate e = RunEstimate(toy.AsProblem(), o);
  EXPECT_TRUE(e.target_reached);
  EXPECT_LE(std::sqrt((1 - e.p) / static_cast<double>(e.failures)), 0.1);
  // It stopped within one batch of needing to.
  EXPECT_GT(std::sqrt((1 - e.p) / static_cast<double>(e.failures - 20)), 0.1 * 0.9);
  o.max_runs = 300;
  const Estimate capped = RunEstimate(toy.AsProblem(), o);
  EXPECT_EQ(capped.runs, 300u);
  EXPECT_FALSE(capped.target_reached);
}

TEST(Estimate, TheSameSeedGivesTheSameEstimate) {
  const Toy toy = AtLevel(1e-2);
  for (const char* method : {"mc", "ce", "ams", "mixture"}) {
    EstimateOptions o;
    o.method = EstimateMethodFromName(method);
    o.max_runs = 20000;
    const Estimate a = RunEstimate(toy.AsProblem(), o), b = RunEstimate(toy.AsProblem(), o);
    EXPECT_EQ(a.p, b.p) << method;
    EXPECT_EQ(a.runs, b.runs) << method;
    ASSERT_EQ(a.worst.size(), b.worst.size());
    for (std::size_t i = 0; i < a.worst.size(); ++i) EXPECT_EQ(a.worst[i].point, b.worst[i].point);
    o.seed = 2;
    EXPECT_NE(RunEstimate(toy.AsProblem(), o).p, a.p) << method;
  }
}

TEST(Estimate, WorstRunsAreTheLowestScoresInOrder) {
  const Toy toy = AtLevel(1e-2);
  EstimateOptions o;
  o.method = EstimateMethod::kCe;
  o.keep_worst = 5;
  const Problem problem = toy.AsProblem();
  const Estimate e = RunEstimate(problem, o);
  ASSERT_EQ(e.worst.size(), 5u);
  for (std::size_t i = 0; i < e.worst.size(); ++i) {
    // The kept point scores what was reported, and the scores ascend.
    EXPECT_EQ(problem.score({e.worst[i].point}, 0)[0].score, e.worst[i].score);
    if (i > 0) {
      EXPECT_LE(e.worst[i - 1].score, e.worst[i].score);
    }
  }
  // The final stage's runs are among those offered: none scored below the worst kept.
  EXPECT_LE(e.worst.front().score, *std::min_element(e.scores.begin(), e.scores.end()));
}

TEST(Estimate, ImportanceWeightsGiveTheNominalLowerTail) {
  // Weighted by p/q and divided by the run count, the final stage's scores have the lower tail
  // they have under p: mean(w 1{score < a}) estimates P_p(score < a) = Σ π_c P(N(0,1) > t_c − a).
  const Toy toy = AtLevel(1e-4);
  EstimateOptions o;
  o.method = EstimateMethod::kCe;
  o.relative_error = 0.05;
  o.max_runs = 200000;
  const Estimate e = RunEstimate(toy.AsProblem(), o);
  ASSERT_GT(e.weights.size(), 1000u);
  const double n = static_cast<double>(e.weights.size());
  for (double a : {0.0, 0.2, 0.5}) {
    double sum = 0.0, sum2 = 0.0;
    for (std::size_t i = 0; i < e.weights.size(); ++i) {
      const double v = e.weights[i] * (e.scores[i] < a);
      sum += v, sum2 += v * v;
    }
    const double mean = sum / n, se = std::sqrt((sum2 / n - mean * mean) / (n - 1));
    double exact = 0.0;
    for (std::size_t c = 0; c < 3; ++c) exact += toy.prior[c] * UpperTail(toy.thresholds[c] - a);
    EXPECT_NEAR(mean, exact, 4.0 * se) << "a = " << a;
  }
  // The proposal moved: unweighted, failures are far more common than p.
  EXPECT_GT(static_cast<double>(e.failures) / n, 100.0 * toy.Exact());
}

TEST(Estimate, BadOptionsAreRefusedBeforeAnyRun) {
  const Toy toy = AtLevel(1e-2);
  int calls = 0;
  Problem problem = toy.AsProblem();
  const auto inner = problem.score;
  problem.score = [&](const std::vector<StandardPoint>& p, std::uint64_t r) { ++calls; return inner(p, r); };
  EstimateOptions o;
  EXPECT_THROW(EstimateMethodFromName("is"), std::invalid_argument);
  o.method = EstimateMethod::kAms;
  o.ams_kill = o.ams_particles;
  EXPECT_THROW(RunEstimate(problem, o), std::invalid_argument);
  o = EstimateOptions{};
  o.method = EstimateMethod::kMixture;
  o.mixture_defensive = 0.0;  // no defensive component: weights unbounded
  EXPECT_THROW(RunEstimate(problem, o), std::invalid_argument);
  EXPECT_EQ(calls, 0);
}

}  // namespace
}  // namespace saa::sampler
