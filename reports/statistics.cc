#include "reports/statistics.h"

#include <algorithm>
#include <cmath>

#include <boost/math/distributions/beta.hpp>
#include <boost/math/distributions/binomial.hpp>
#include <boost/math/distributions/normal.hpp>

namespace saa::reports {
namespace {
double NormalQuantile(double p) { return boost::math::quantile(boost::math::normal_distribution<double>(), p); }
}  // namespace

Interval WilsonInterval(std::uint64_t k, std::uint64_t n, double confidence) {
  if (n == 0) return {0.0, 1.0};
  const double z = NormalQuantile(0.5 + confidence / 2.0);
  const double nn = static_cast<double>(n), p = static_cast<double>(k) / nn;
  const double denom = 1.0 + z * z / nn;
  const double centre = (p + z * z / (2 * nn)) / denom;
  const double half = z * std::sqrt(p * (1 - p) / nn + z * z / (4 * nn * nn)) / denom;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

double ClopperPearsonUpper(std::uint64_t k, std::uint64_t n, double confidence) {
  if (n == 0 || k >= n) return 1.0;
  // The upper bound is the `confidence` quantile of Beta(k + 1, n − k).
  const boost::math::beta_distribution<double> beta(static_cast<double>(k) + 1.0, static_cast<double>(n - k));
  return boost::math::quantile(beta, confidence);
}

double McNemarExactP(std::uint64_t b, std::uint64_t c) {
  const std::uint64_t n = b + c;
  if (n == 0) return 1.0;
  const boost::math::binomial_distribution<double> bin(static_cast<double>(n), 0.5);
  return std::min(1.0, 2.0 * boost::math::cdf(bin, static_cast<double>(std::min(b, c))));
}

double McNemarOneSidedP(std::uint64_t b, std::uint64_t c) {
  const std::uint64_t n = b + c;
  if (n == 0 || c == 0) return 1.0;
  const boost::math::binomial_distribution<double> bin(static_cast<double>(n), 0.5);
  return boost::math::cdf(boost::math::complement(bin, static_cast<double>(c) - 1.0));  // P(X ≥ c)
}

double TwoProportionOneSidedP(std::uint64_t k1, std::uint64_t n1, std::uint64_t k2, std::uint64_t n2) {
  if (n1 == 0 || n2 == 0) return 1.0;
  const double p1 = static_cast<double>(k1) / static_cast<double>(n1), p2 = static_cast<double>(k2) / static_cast<double>(n2);
  const double pooled = static_cast<double>(k1 + k2) / static_cast<double>(n1 + n2);
  const double se = std::sqrt(pooled * (1 - pooled) * (1.0 / static_cast<double>(n1) + 1.0 / static_cast<double>(n2)));
  if (se == 0.0) return 1.0;
  return boost::math::cdf(boost::math::complement(boost::math::normal_distribution<double>(), (p2 - p1) / se));
}

RiskRatio RiskRatioKatz(std::uint64_t k1, std::uint64_t n1, std::uint64_t k0, std::uint64_t n0, double confidence) {
  double a = static_cast<double>(k1), b = static_cast<double>(k0);
  double m1 = static_cast<double>(n1), m0 = static_cast<double>(n0);
  if (k1 == 0 || k0 == 0) a += 0.5, b += 0.5, m1 += 0.5, m0 += 0.5;
  RiskRatio rr;
  rr.value = (a / m1) / (b / m0);
  const double se = std::sqrt(1.0 / a - 1.0 / m1 + 1.0 / b - 1.0 / m0);
  const double z = NormalQuantile(0.5 + confidence / 2.0);
  rr.ci = {rr.value * std::exp(-z * se), rr.value * std::exp(z * se)};
  return rr;
}

}  // namespace saa::reports

namespace saa::reports {

// Shewchuk's grow-expansion with zero elimination (as in CPython's math.fsum): after each Add,
// the partials are non-overlapping, ordered by magnitude, and sum exactly to every x added.
void ExactSum::Add(double x) {
  std::size_t kept = 0;
  for (std::size_t j = 0; j < partials_.size(); ++j) {
    double y = partials_[j];
    if (std::fabs(x) < std::fabs(y)) std::swap(x, y);
    const double hi = x + y;
    const double lo = y - (hi - x);
    if (lo != 0.0) partials_[kept++] = lo;
    x = hi;
  }
  partials_.resize(kept);
  if (x != 0.0 || partials_.empty()) partials_.push_back(x);
}

void ExactSum::Add(const ExactSum& other) {
  for (double p : other.partials_) Add(p);
}

double ExactSum::Value() const {
  std::size_t n = partials_.size();
  if (n == 0) return 0.0;
  double hi = partials_[--n], lo = 0.0;
  while (n > 0) {
    const double x = hi, y = partials_[--n];
    hi = x + y;
    lo = y - (hi - x);
    if (lo != 0.0) break;
  }
  // Round half to even across the partials below: when the remainder is exactly half an ulp
  // and the next partial has its sign, the correctly rounded sum is the other neighbour.
  if (n > 0 && ((lo < 0.0 && partials_[n - 1] < 0.0) || (lo > 0.0 && partials_[n - 1] > 0.0))) {
    const double y = lo * 2.0, x = hi + y;
    if (y == x - hi) hi = x;
  }
  return hi;
}

std::vector<double> ExactSum::Canonical() const {
  std::vector<double> terms;
  ExactSum rest = *this;
  for (;;) {
    const double v = rest.Value();
    if (v == 0.0) break;
    terms.push_back(v);
    rest.Add(-v);  // exact: the remainder of the sum after its rounded value
  }
  return terms;
}

ExactSum ExactSum::FromTerms(const std::vector<double>& terms) {
  ExactSum s;
  for (double t : terms) s.Add(t);
  return s;
}

}  // namespace saa::reports
