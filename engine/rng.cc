#include "engine/rng.h"

#include <cmath>

namespace saa::engine {
namespace {

constexpr int kLayers = rng_internal::kZigguratLayers;
constexpr double kR = 3.442619855899;          // start of the tail
constexpr double kV = 9.91256303526217e-3;     // area of each layer

// Uniforms beyond the first word, drawn on demand in a fixed order.
class ExtraUniforms {
 public:
  ExtraUniforms(const CounterRng& rng, std::uint64_t i, std::uint64_t j, std::uint64_t slot)
      : rng_(rng), i_(i), j_(j), slot_(slot) {}
  std::uint64_t NextWord() {
    if (used_ == 4) words_ = rng_.Words(i_, j_, slot_ + 1 + blocks_++), used_ = 0;
    return words_[used_++];
  }
  double Next() { return UniformOpen01(NextWord()); }

 private:
  const CounterRng& rng_;
  std::uint64_t i_, j_, slot_;
  r123::Philox4x64::ctr_type words_{};
  int used_ = 4;
  std::uint64_t blocks_ = 0;
};

}  // namespace

namespace rng_internal {

ZigguratTables MakeZigguratTables() {
  ZigguratTables t{};
  double f = std::exp(-0.5 * kR * kR);
  t.x[0] = kV / f;
  t.x[1] = kR;
  t.x[kLayers] = 0.0;
  for (int i = 2; i < kLayers; ++i) {
    t.x[i] = std::sqrt(-2.0 * std::log(kV / t.x[i - 1] + f));
    f = std::exp(-0.5 * t.x[i] * t.x[i]);
  }
  for (int i = 0; i < kLayers; ++i) t.ratio[i] = t.x[i + 1] / t.x[i];
  return t;
}

double ZigguratOutside(std::uint64_t word, const CounterRng& rng, std::uint64_t i, std::uint64_t j, std::uint64_t slot) {
  const ZigguratTables& t = Ziggurat();
  ExtraUniforms extra(rng, i, j, slot);
  for (;;) {
    const double u = 2.0 * UniformOpen01(word) - 1.0;
    const int layer = static_cast<int>(word & (kLayers - 1));
    if (std::abs(u) < t.ratio[layer]) return u * t.x[layer];  // inside the rectangle: done
    if (layer == 0) {
      // The tail beyond R (Marsaglia 1964).
      double x, y;
      do {
        x = std::log(extra.Next()) / kR;
        y = std::log(extra.Next());
      } while (-2.0 * y < x * x);
      return u < 0.0 ? x - kR : kR - x;
    }
    // The wedge between the rectangle and the density.
    const double x = u * t.x[layer];
    const double f0 = std::exp(-0.5 * (t.x[layer] * t.x[layer] - x * x));
    const double f1 = std::exp(-0.5 * (t.x[layer + 1] * t.x[layer + 1] - x * x));
    if (f1 + extra.Next() * (f0 - f1) < 1.0) return x;
    // Rejected: start over with a fresh word.
    word = extra.NextWord();
  }
}

}  // namespace rng_internal
}  // namespace saa::engine
