// Mixture importance sampling on problems with exact answers and several separated failure
// regions: continuous, discrete and mixed, at p ≈ 1e-3, 1e-5 and 1e-7. Each is compared with
// single-component cross-entropy on the same problem, and one problem hides a mode from the fit.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>

#include "sampler/estimate.h"

namespace saa::sampler {
namespace {

double UpperTail(double t) { return 0.5 * std::erfc(t / std::sqrt(2.0)); }
double InverseUpperTail(double p) {  // t with P(N(0,1) > t) = p, by bisection
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (UpperTail(mid) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

struct Toy {
  std::string name;
  Problem problem;
  double exact = 0.0;
};

// Continuous: three regions in 12 standard normals, two of them on opposite sides of one
// coordinate, which no single normal proposal covers: z₀ > b, z₀ < −b or z₁ > b. The problem
// gives no labels, so the modes must be found by clustering. p = 1 − (1 − 2q)(1 − q), q = P(N > b).
Toy Continuous(double level) {
  const double q = level / 3.0;  // near enough: the regions barely overlap
  const double b = InverseUpperTail(q), qb = UpperTail(b);
  Toy t{"continuous", {}, 1.0 - (1.0 - 2.0 * qb) * (1.0 - qb)};
  t.problem.space.continuous = 12;
  t.problem.score = [b](const std::vector<StandardPoint>& points, std::uint64_t) {
    std::vector<Evaluation> out;
    for (const StandardPoint& s : points) out.push_back({b - std::max(std::abs(s.z[0]), s.z[1]), {}, -1});
    return out;
  };
  return t;
}

// Discrete: six coordinates of ten categories, category 9 of probability r. Rule A is
// d₀ = d₁ = d₂ = 9, rule B is d₃ = d₄ = d₅ = 9; the score counts the conditions the nearer rule
// still misses, and the problem labels the run by that rule. p = 2r³ − r⁶.
Toy Discrete(double level) {
  const double r = std::cbrt(level / 2.0);
  Toy t{"discrete", {}, 2.0 * r * r * r - std::pow(r, 6.0)};
  std::vector<double> prior(10, (1.0 - r) / 9.0);
  prior[9] = r;
  t.problem.space.discrete.assign(6, prior);
  t.problem.score = [](const std::vector<StandardPoint>& points, std::uint64_t) {
    std::vector<Evaluation> out;
    for (const StandardPoint& s : points) {
      const int a = (s.d[0] == 9) + (s.d[1] == 9) + (s.d[2] == 9), c = (s.d[3] == 9) + (s.d[4] == 9) + (s.d[5] == 9);
      out.push_back({2.5 - std::max(a, c), {}, a >= c ? 0 : 1});
    }
    return out;
  };
  return t;
}

// Mixed: a category c ~ (0.6, 0.3, 0.1) decides where failure lies, in 10 standard normals:
// c = 0 fails for z₀ > b, c = 1 for z₀ < −b, c = 2 for z₁ > b. The run is labelled by c.
// p = P(N > b) whatever c, and a product proposal would have to move z₀ both ways at once.
Toy Mixed(double level) {
  const double b = InverseUpperTail(level);
  Toy t{"mixed", {}, UpperTail(b)};
  t.problem.space.continuous = 10;
  t.problem.space.discrete = {{0.6, 0.3, 0.1}};
  t.problem.score = [b](const std::vector<StandardPoint>& points, std::uint64_t) {
    std::vector<Evaluation> out;
    for (const StandardPoint& s : points) {
      const double v = s.d[0] == 0 ? s.z[0] : s.d[0] == 1 ? -s.z[0] : s.z[1];
      out.push_back({b - v, {}, s.d[0]});
    }
    return out;
  };
  return t;
}

struct Summary {
  int seeds = 0, covered = 0, reliable = 0;
  double mean = 0.0, sd = 0.0, mean_runs = 0.0;
};

Summary Repeat(const Toy& toy, EstimateMethod method, int seeds, double relative_error = 0.2) {
  Summary s;
  std::vector<double> estimates;
  for (int k = 0; k < seeds; ++k) {
    EstimateOptions o;
    o.method = method;
    o.relative_error = relative_error;
    o.max_runs = 400000;
    o.seed = 7000 + static_cast<std::uint64_t>(k);
    const Estimate e = RunEstimate(toy.problem, o);
    estimates.push_back(e.p);
    s.covered += e.ci_lo <= toy.exact && toy.exact <= e.ci_hi;
    s.reliable += e.warnings.empty();
    s.mean_runs += static_cast<double>(e.runs) / seeds;
  }
  s.seeds = seeds;
  s.mean = std::accumulate(estimates.begin(), estimates.end(), 0.0) / seeds;
  for (double v : estimates) s.sd += (v - s.mean) * (v - s.mean) / (seeds - 1);
  s.sd = std::sqrt(s.sd);
  return s;
}

void ExpectBetterThanCrossEntropy(const Toy& toy, double level) {
  SCOPED_TRACE(toy.name + " at p = " + std::to_string(toy.exact));
  const Summary mix = Repeat(toy, EstimateMethod::kMixture, 40);
  const Summary ce = Repeat(toy, EstimateMethod::kCe, 10);
  std::printf("%s p=%.3g: mixture %d of %d covered, %d reliable, mean %.4g (sd %.3g), %.0f runs; ce %.0f runs, mean %.4g\n",
              toy.name.c_str(), toy.exact, mix.covered, mix.seeds, mix.reliable, mix.mean, mix.sd, mix.mean_runs, ce.mean_runs,
              ce.mean);
  // A 95 % interval covers at about its nominal rate: at least 80 % of 40 seeds.
  EXPECT_GE(mix.covered, 32) << mix.covered << " of " << mix.seeds;
  // Unbiased: the mean over seeds within four of its standard errors.
  EXPECT_NEAR(mix.mean, toy.exact, 4.0 * mix.sd / std::sqrt(mix.seeds));
  // Far cheaper than Monte Carlo at the same relative error, (1 − p)/(p RE²) runs, and than one
  // product proposal.
  EXPECT_LT(mix.mean_runs, 0.1 * (1.0 - toy.exact) / (toy.exact * 0.04)) << level;
  EXPECT_LT(mix.mean_runs, ce.mean_runs);
}

TEST(Mixture, ContinuousModesAt1em3) { ExpectBetterThanCrossEntropy(Continuous(1e-3), 1e-3); }
TEST(Mixture, ContinuousModesAt1em5) { ExpectBetterThanCrossEntropy(Continuous(1e-5), 1e-5); }
TEST(Mixture, ContinuousModesAt1em7) { ExpectBetterThanCrossEntropy(Continuous(1e-7), 1e-7); }
TEST(Mixture, DiscreteModesAt1em3) { ExpectBetterThanCrossEntropy(Discrete(1e-3), 1e-3); }
TEST(Mixture, DiscreteModesAt1em5) { ExpectBetterThanCrossEntropy(Discrete(1e-5), 1e-5); }
TEST(Mixture, DiscreteModesAt1em7) { ExpectBetterThanCrossEntropy(Discrete(1e-7), 1e-7); }
TEST(Mixture, MixedModesAt1em3) { ExpectBetterThanCrossEntropy(Mixed(1e-3), 1e-3); }
TEST(Mixture, MixedModesAt1em5) { ExpectBetterThanCrossEntropy(Mixed(1e-5), 1e-5); }
TEST(Mixture, MixedModesAt1em7) { ExpectBetterThanCrossEntropy(Mixed(1e-7), 1e-7); }

// Two modes, one of which the fit cannot see: z₀ > b (p 1e-3) fails by a margin that guides the
// stages; z₁ > c (p 5e-4) fails with no near miss to lead there (its score is a flat +10
// outside it), and is too rare for the stages' defensive draws to meet often enough to fit. The
// components all go to the first mode; the second is sampled only through the defensive
// component, one run in five, with weight at most 5. The estimate stays unbiased over seeds, and
// the report says that uncovered failures carry much of it. (In some seeds the defensive draws
// meet the second mode often enough during the stages for it to get a component: then it is
// covered, and nothing is to be said.)
TEST(Mixture, TheDefensiveComponentKeepsAnEstimateUnbiasedWhenTheFitMissesAMode) {
  const double b = InverseUpperTail(1e-3), c = InverseUpperTail(5e-4);
  const double qa = UpperTail(b), qb = UpperTail(c), exact = 1.0 - (1.0 - qa) * (1.0 - qb);
  Problem problem;
  problem.space.continuous = 6;
  problem.score = [b, c](const std::vector<StandardPoint>& points, std::uint64_t) {
    std::vector<Evaluation> out;
    for (const StandardPoint& s : points) out.push_back({std::min(b - s.z[0], s.z[1] > c ? -1.0 : 10.0), {}, -1});
    return out;
  };
  const int seeds = 30;
  double mean = 0.0, mean_sq = 0.0;
  int warned = 0;
  for (int k = 0; k < seeds; ++k) {
    EstimateOptions o;
    o.method = EstimateMethod::kMixture;
    o.relative_error = 1e-6;  // never reached: every seed spends its whole budget
    o.max_runs = 100000;
    o.seed = 9100 + static_cast<std::uint64_t>(k);
    const Estimate e = RunEstimate(problem, o);
    mean += e.p / seeds, mean_sq += e.p * e.p / seeds;
    bool says = false;
    for (const std::string& w : e.warnings) says = says || w.find("do not cover") != std::string::npos;
    warned += says;
  }
  const double sd = std::sqrt((mean_sq - mean * mean) * seeds / (seeds - 1.0));
  std::printf("missed mode, p=%.3g: mean %.4g (sd %.3g), %d of %d warned\n", exact, mean, sd, warned, seeds);
  // Without the second mode the estimate would be the first's alone: it is p, within four
  // standard errors, and well above the first mode's share.
  EXPECT_NEAR(mean, exact, 4.0 * sd / std::sqrt(seeds));
  EXPECT_GT(mean, qa + 0.5 * qb);
  EXPECT_GE(warned, seeds / 2);
}

}  // namespace
}  // namespace saa::sampler
