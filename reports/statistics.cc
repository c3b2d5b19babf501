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
