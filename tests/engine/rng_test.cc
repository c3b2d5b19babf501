#include "engine/rng.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace saa::engine {
namespace {

// Kolmogorov–Smirnov statistic of a sample against the standard normal CDF.
double KsAgainstNormal(std::vector<double> x) {
  std::sort(x.begin(), x.end());
  const double n = static_cast<double>(x.size());
  double d = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double cdf = 0.5 * std::erfc(-x[i] / std::sqrt(2.0));
    const double rank = static_cast<double>(i);
    d = std::max({d, (rank + 1) / n - cdf, cdf - rank / n});
  }
  return d;
}

TEST(CounterRng, IsAPureFunctionOfItsKeyAndCounter) {
  const CounterRng a(42, 7, Stream::kLidarNoise), b(42, 7, Stream::kLidarNoise);
  EXPECT_EQ(a.Words(3, 9)[0], b.Words(3, 9)[0]);
  EXPECT_NE(a.Words(3, 9)[0], a.Words(3, 10)[0]);
  EXPECT_NE(a.Words(3, 9)[0], a.Words(3, 9, 1)[0]);
  EXPECT_NE(a.Words(3, 9)[0], CounterRng(42, 8, Stream::kLidarNoise).Words(3, 9)[0]);
  EXPECT_NE(a.Words(3, 9)[0], CounterRng(42, 7, Stream::kGeometry).Words(3, 9)[0]);
  EXPECT_NE(a.Words(3, 9)[0], CounterRng(43, 7, Stream::kLidarNoise).Words(3, 9)[0]);
}

TEST(CounterRng, UniformIsOpenAndUnbiased) {
  EXPECT_GT(UniformOpen01(0), 0.0);
  EXPECT_LT(UniformOpen01(~std::uint64_t{0}), 1.0);
  const CounterRng rng(1, 0, Stream::kGeometry);
  double sum = 0;
  const int n = 200000;
  for (int i = 0; i < n / 4; ++i) {
    for (std::uint64_t w : rng.Words(0, static_cast<std::uint64_t>(i)).v) sum += UniformOpen01(w);
  }
  EXPECT_NEAR(sum / n, 0.5, 4 * std::sqrt(1.0 / 12 / n));
}

TEST(Ziggurat, MatchesTheStandardNormal) {
  // 200 000 draws: KS distance well inside the 1 % critical value 1.63 / √n, and the moments.
  const CounterRng rng(9, 1, Stream::kLidarNoise);
  std::vector<double> z;
  const int n = 200000;
  for (int i = 0; i < n / 4; ++i) {
    const auto w = rng.Words(0, static_cast<std::uint64_t>(i));
    for (int k = 0; k < 4; ++k) z.push_back(ZigguratNormal(w[k], rng, 0, 4 * static_cast<std::uint64_t>(i) + k, 2));
  }
  double m1 = 0, m2 = 0, m4 = 0, tail = 0;
  for (double v : z) m1 += v, m2 += v * v, m4 += v * v * v * v, tail += std::abs(v) > 3.442619855899;
  m1 /= n, m2 /= n, m4 /= n;
  EXPECT_NEAR(m1, 0.0, 4 / std::sqrt(double(n)));
  EXPECT_NEAR(m2, 1.0, 4 * std::sqrt(2.0 / n));
  EXPECT_NEAR(m4, 3.0, 4 * std::sqrt(96.0 / n));
  // P(|Z| > R) = erfc(R / √2) = 5.76e-4: the tail sampler is exercised and right.
  EXPECT_NEAR(tail / n, std::erfc(3.442619855899 / std::sqrt(2.0)), 4 * std::sqrt(5.76e-4 / n));
  EXPECT_LT(KsAgainstNormal(z), 1.63 / std::sqrt(double(n)));
}

TEST(Ziggurat, BoxMullerPairIsStandardNormalToo) {
  const CounterRng rng(5, 0, Stream::kPilot);
  std::vector<double> z;
  for (int i = 0; i < 50000; ++i) {
    const auto w = rng.Words(0, static_cast<std::uint64_t>(i));
    double a, b;
    StandardNormalPair(w[0], w[1], a, b);
    z.push_back(a), z.push_back(b);
  }
  EXPECT_LT(KsAgainstNormal(z), 1.63 / std::sqrt(double(z.size())));
}

}  // namespace
}  // namespace saa::engine
