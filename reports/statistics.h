#pragma once

#include <cstdint>

namespace saa::reports {

struct Interval {
  double lo = 0.0, hi = 0.0;
};

/// Wilson score interval for k successes in n trials at two-sided confidence `confidence`.
Interval WilsonInterval(std::uint64_t k, std::uint64_t n, double confidence = 0.95);

/// One-sided Clopper–Pearson upper bound: the largest p with P(X ≤ k | n, p) ≥ 1 − confidence.
/// 1 when k = n. Beta quantiles from Boost.Math.
double ClopperPearsonUpper(std::uint64_t k, std::uint64_t n, double confidence = 0.95);

/// Exact two-sided McNemar test on b and c discordant pairs: 2 P(X ≤ min(b, c)), X ~ Bin(b + c, ½),
/// capped at 1; 1 when b + c = 0.
double McNemarExactP(std::uint64_t b, std::uint64_t c);

/// One-sided McNemar p-value for "the second is worse" (c > b): P(X ≥ c), X ~ Bin(b + c, ½).
double McNemarOneSidedP(std::uint64_t b, std::uint64_t c);

/// Two-proportion z-test, one-sided p-value for p2 > p1 (pooled variance); 1 when undefined.
double TwoProportionOneSidedP(std::uint64_t k1, std::uint64_t n1, std::uint64_t k2, std::uint64_t n2);

/// Risk ratio (k1/n1) / (k0/n0) with a Katz log interval; 0.5 is added to both counts when either
/// is zero (Haldane–Anscombe), so the ratio is always finite.
struct RiskRatio {
  double value = 0.0;
  Interval ci;
};
RiskRatio RiskRatioKatz(std::uint64_t k1, std::uint64_t n1, std::uint64_t k0, std::uint64_t n0, double confidence = 0.95);

}  // namespace saa::reports

#include <vector>

namespace saa::reports {

/// The exact sum of finite doubles, kept as a Shewchuk expansion (non-overlapping partials,
/// as Python's math.fsum keeps them). Its Value() is the sum correctly rounded, so it does not
/// depend on the order of the additions: reports of any encounter ranges merge into exactly
/// the report of one run over their union. Canonical() is the same exact value written as a
/// unique list (each term the rounded remainder of the ones before), for reports to carry.
class ExactSum {
 public:
  ExactSum() = default;
  void Add(double x);
  void Add(const ExactSum& other);
  double Value() const;
  std::vector<double> Canonical() const;
  /// From a Canonical() list (or any list of finite doubles: their exact sum).
  static ExactSum FromTerms(const std::vector<double>& terms);
  bool operator==(const ExactSum& o) const { return Canonical() == o.Canonical(); }

 private:
  std::vector<double> partials_;  // increasing magnitude, non-overlapping
};

}  // namespace saa::reports
