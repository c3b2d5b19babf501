#include "reports/statistics.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace saa::reports {
namespace {

// P(X ≤ k) for X ~ Bin(n, p), summed directly: an independent check on Boost's quantiles.
double BinomialCdf(std::uint64_t k, std::uint64_t n, double p) {
  double term = std::pow(1 - p, static_cast<double>(n)), sum = 0.0;
  for (std::uint64_t i = 0; i <= k; ++i) {
    sum += term;
    term *= static_cast<double>(n - i) / static_cast<double>(i + 1) * p / (1 - p);
  }
  return sum;
}

TEST(Statistics, WilsonIntervalMatchesPublishedValues) {
  // Newcombe (1998), Table I: 0/10 → [0, 0.2775]; 5/10 → [0.2366, 0.7634]; 10/10 → [0.7225, 1].
  Interval w = WilsonInterval(0, 10);
  EXPECT_NEAR(w.lo, 0.0, 1e-12);
  EXPECT_NEAR(w.hi, 0.2775, 5e-5);
  w = WilsonInterval(5, 10);
  EXPECT_NEAR(w.lo, 0.2366, 5e-5);
  EXPECT_NEAR(w.hi, 0.7634, 5e-5);
  w = WilsonInterval(10, 10);
  EXPECT_NEAR(w.lo, 0.7225, 5e-5);
  EXPECT_NEAR(w.hi, 1.0, 1e-12);
  // Newcombe Table I, 81/263: [0.2553, 0.3662].
  w = WilsonInterval(81, 263);
  EXPECT_NEAR(w.lo, 0.2553, 5e-5);
  EXPECT_NEAR(w.hi, 0.3662, 5e-5);
}

TEST(Statistics, ClopperPearsonUpperBound) {
  // 0 of n: 1 − α^(1/n) in closed form ("rule of three" ≈ 3/n); 0/100 → 0.0295.
  for (std::uint64_t n : {1, 10, 100, 3000}) {
    EXPECT_NEAR(ClopperPearsonUpper(0, n, 0.95), 1 - std::pow(0.05, 1.0 / static_cast<double>(n)), 1e-12) << n;
  }
  EXPECT_NEAR(ClopperPearsonUpper(0, 100, 0.95), 0.0295, 5e-5);
  EXPECT_EQ(ClopperPearsonUpper(10, 10, 0.95), 1.0);  // n of n
  // In general the bound p solves P(X ≤ k | n, p) = 1 − C.
  for (const auto& [k, n] : {std::pair{1, 10}, {5, 10}, {3, 200}, {17, 1000}}) {
    const double p = ClopperPearsonUpper(k, n, 0.95);
    EXPECT_NEAR(BinomialCdf(k, n, p), 0.05, 1e-9) << k << "/" << n;
    EXPECT_NEAR(BinomialCdf(k, n, ClopperPearsonUpper(k, n, 0.99)), 0.01, 1e-9);
  }
}

TEST(Statistics, McNemarExactAgainstHandComputedValues) {
  // b = 1, c = 9: X ~ Bin(10, ½), P(X ≤ 1) = 11/1024 → two-sided 22/1024; P(X ≥ 9) = 11/1024.
  EXPECT_NEAR(McNemarExactP(1, 9), 22.0 / 1024.0, 1e-12);
  EXPECT_NEAR(McNemarOneSidedP(1, 9), 11.0 / 1024.0, 1e-12);
  EXPECT_NEAR(McNemarOneSidedP(9, 1), 1.0 - 1.0 / 1024.0, 1e-12);  // P(X ≥ 1)
  // b = c = 3: two-sided 2 P(X ≤ 3 | 6) = 2 · 42/64 > 1 → 1.
  EXPECT_EQ(McNemarExactP(3, 3), 1.0);
  EXPECT_EQ(McNemarExactP(0, 0), 1.0);
  // 0 vs 5: 2 / 32.
  EXPECT_NEAR(McNemarExactP(0, 5), 2.0 / 32.0, 1e-12);
}

TEST(Statistics, TwoProportionAndRiskRatio) {
  // 10/100 vs 30/100: pooled 0.2, se = √(0.2 · 0.8 · 0.02) = 0.05657, z = 3.5355, p = 2.03e-4.
  EXPECT_NEAR(TwoProportionOneSidedP(10, 100, 30, 100), 2.0348e-4, 1e-7);
  EXPECT_GT(TwoProportionOneSidedP(30, 100, 10, 100), 0.999);
  const RiskRatio rr = RiskRatioKatz(10, 100, 30, 100);
  EXPECT_NEAR(rr.value, 1.0 / 3.0, 1e-12);
  // Katz: se = √(1/10 − 1/100 + 1/30 − 1/100) = √0.113333 = 0.336650; RR · exp(± 1.959964 se).
  EXPECT_NEAR(rr.ci.lo, (1.0 / 3.0) * std::exp(-1.959964 * 0.336650), 1e-5);
  EXPECT_NEAR(rr.ci.hi, (1.0 / 3.0) * std::exp(1.959964 * 0.336650), 1e-5);
  const RiskRatio zero = RiskRatioKatz(0, 100, 40, 100);  // Haldane–Anscombe: finite
  EXPECT_GT(zero.value, 0.0);
  EXPECT_LT(zero.value, 0.05);
  EXPECT_TRUE(std::isfinite(zero.ci.hi));
}

// Values k 2^-20 with |k| < 2^40: their exact sum is an int64 count of 2^-20, and converting
// that count to double rounds it correctly. The reference needs no floating-point sum at all.
TEST(ExactSum, EqualsTheCorrectlyRoundedSumComputedInIntegers) {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    std::int64_t exact = 0;
    ExactSum s;
    for (int i = 0; i < 2000; ++i) {
      // Mixed magnitudes: cancellation and tiny terms are where naive sums go wrong.
      const int bits = static_cast<int>(rng() % 40);
      const std::int64_t k = static_cast<std::int64_t>(rng() % (std::uint64_t{1} << bits)) * (rng() % 2 ? 1 : -1);
      exact += k;
      const double x = std::ldexp(static_cast<double>(k), -20);
      s.Add(x);
    }
    EXPECT_EQ(s.Value(), std::ldexp(static_cast<double>(exact), -20)) << "trial " << trial;
  }
  ExactSum cancel;
  for (double x : {1e100, 1.0, -1e100}) cancel.Add(x);
  EXPECT_EQ(cancel.Value(), 1.0);  // a naive sum gives 0
  ExactSum tenths;
  for (int i = 0; i < 10; ++i) tenths.Add(0.1);
  EXPECT_EQ(tenths.Value(), 1.0);  // math.fsum([0.1] * 10); a naive sum gives 0.9999999999999999
  // Round half to even across partials: 1 + 2^-53 is a tie, broken by the tiny term below it.
  ExactSum tie;
  for (double x : {1.0, std::ldexp(1.0, -53), std::ldexp(1.0, -80)}) tie.Add(x);
  EXPECT_EQ(tie.Value(), 1.0 + std::ldexp(1.0, -52));
}

TEST(ExactSum, DoesNotDependOnOrderOrGroupingAndItsCanonicalFormIsUnique) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> xs;
  for (int i = 0; i < 5000; ++i) xs.push_back(u(rng) * std::pow(10.0, static_cast<int>(rng() % 20) - 10));
  ExactSum forward;
  for (double x : xs) forward.Add(x);
  std::vector<double> shuffled = xs;
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  // Grouped: three parts summed apart, then merged in another order.
  ExactSum parts[3];
  for (std::size_t i = 0; i < shuffled.size(); ++i) parts[i % 3].Add(shuffled[i]);
  ExactSum grouped = parts[2];
  grouped.Add(parts[0]);
  grouped.Add(parts[1]);
  EXPECT_EQ(grouped.Value(), forward.Value());
  EXPECT_EQ(grouped.Canonical(), forward.Canonical());
  // Canonical terms read back to the same exact sum, and the naive sum of 5 000 terms differs.
  const ExactSum back = ExactSum::FromTerms(forward.Canonical());
  EXPECT_EQ(back.Canonical(), forward.Canonical());
  double naive_forward = 0.0, naive_shuffled = 0.0;
  for (double x : xs) naive_forward += x;
  for (double x : shuffled) naive_shuffled += x;
  EXPECT_NE(naive_forward, naive_shuffled) << "the test data should make the naive sum order-dependent";
  ExactSum empty;
  EXPECT_EQ(empty.Value(), 0.0);
  EXPECT_TRUE(empty.Canonical().empty());
}

// How likely a gate at target U passes on n runs of a system whose true rate is p: the
// probability that the count K ~ Bin(n, p) is at most k*, the largest count whose one-sided
// 95 % Clopper–Pearson bound is at most U.
double GatePassProbability(std::uint64_t n, double u, double p) {
  if (ClopperPearsonUpper(0, n, 0.95) > u) return 0.0;
  std::uint64_t k = 0;
  while (ClopperPearsonUpper(k + 1, n, 0.95) <= u) ++k;
  return BinomialCdf(k, n, p);
}

TEST(Statistics, TheSampleSizeTableOfTheConceptsPageIsWhatTheGateComputes) {
  std::ifstream file(SAA_SOURCE_DIR "/docs/concepts.md");
  ASSERT_TRUE(file) << "docs/concepts.md";
  std::string line;
  while (std::getline(file, line) && line.find("<!-- sample-size table") == std::string::npos) {
  }
  std::getline(file, line), std::getline(file, line);  // the header and its rule
  int rows = 0;
  while (std::getline(file, line) && line.rfind("| ", 0) == 0) {
    std::vector<double> cells;
    std::stringstream row(line.substr(1));
    for (std::string cell; std::getline(row, cell, '|');) {
      cell.erase(std::remove(cell.begin(), cell.end(), ' '), cell.end());
      if (!cell.empty()) cells.push_back(std::stod(cell));
    }
    ASSERT_EQ(cells.size(), 4u) << line;
    const double u = cells[0];
    const auto n0 = static_cast<std::uint64_t>(cells[1]), n_half = static_cast<std::uint64_t>(cells[2]),
               n_quarter = static_cast<std::uint64_t>(cells[3]);
    SCOPED_TRACE(line);
    // A perfect record: the fewest runs whose bound reaches U.
    EXPECT_LE(ClopperPearsonUpper(0, n0, 0.95), u);
    EXPECT_GT(ClopperPearsonUpper(0, n0 - 1, 0.95), u);
    // Enough runs to pass with 90 % probability, and not wildly more (10 % fewer fall short).
    EXPECT_GE(GatePassProbability(n_half, u, u / 2), 0.9);
    EXPECT_LT(GatePassProbability(n_half * 9 / 10, u, u / 2), 0.9);
    EXPECT_GE(GatePassProbability(n_quarter, u, u / 4), 0.9);
    EXPECT_LT(GatePassProbability(n_quarter * 9 / 10, u, u / 4), 0.9);
    ++rows;
  }
  EXPECT_EQ(rows, 7) << "the table's rows were not found";
}

}  // namespace
}  // namespace saa::reports
