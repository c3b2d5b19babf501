#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

#include <Random123/philox.h>

namespace saa::engine {

/// Which consumer a random draw belongs to. Each gets its own stream, so adding a noise source
/// never moves the draws of another (STYLE: randomness).
enum class Stream : std::uint64_t {
  kGeometry = 1,     ///< the sampler's encounter geometry
  kPilot = 2,        ///< pilot-model randomness
  kLidarNoise = 3,   ///< range noise and dropout, indexed by (scan, beam)
  kModelSpare = 4,   ///< the sampler's unused slots of the parameter vector x
  kEstimator = 5,    ///< rare-event estimators' proposals and moves, indexed by run
  kConformance = 6,  ///< saa check-avoider's random inputs, indexed by case
  kDesign = 7,       ///< a sweep's Latin hypercube, indexed by axis
};

/// Counter-based random numbers (Random123's Philox4x64-10): the draw at (seed, encounter,
/// stream, i, j) is a pure function of those five numbers. No state, so any encounter, scan or
/// beam can be drawn alone, in any order, on any thread, with the same result.
class CounterRng {
 public:
  CounterRng(std::uint64_t seed, std::uint64_t encounter, Stream stream)
      : key_{{seed, encounter}}, stream_(static_cast<std::uint64_t>(stream)) {}

  /// Four independent 64-bit words for counter (i, j, slot). Slots separate uses of the same
  /// (i, j): e.g. the main draw and the rare extra words a rejection sampler needs.
  r123::Philox4x64::ctr_type Words(std::uint64_t i, std::uint64_t j, std::uint64_t slot = 0) const {
    return r123::Philox4x64()({{stream_, i, j, slot}}, key_);
  }

 private:
  r123::Philox4x64::key_type key_;
  std::uint64_t stream_;
};

/// Uniforms in sequence from one (seed, encounter, stream, i): the words of counters
/// (i, 0), (i, 1), … four at a time. For consumers that draw a variable number of values (the
/// sampler's geometry, the estimators' proposals), where a per-draw counter would be awkward.
class UniformSequence {
 public:
  UniformSequence(std::uint64_t seed, std::uint64_t encounter, Stream stream, std::uint64_t i = 0)
      : rng_(seed, encounter, stream), i_(i) {}
  std::uint64_t Word() {
    if (used_ == 4) words_ = rng_.Words(i_, block_++), used_ = 0;
    return words_[used_++];
  }
  double Uniform();  // defined below UniformOpen01

 private:
  CounterRng rng_;
  std::uint64_t i_;
  r123::Philox4x64::ctr_type words_{};
  int used_ = 4;
  std::uint64_t block_ = 0;
};

/// Uniform on the open interval (0, 1) from the top 52 bits: (n + ½) 2⁻⁵², never 0 (log() is
/// safe) and never 1 (with 53 bits the largest value would round up to exactly 1).
inline double UniformOpen01(std::uint64_t word) {
  return (static_cast<double>(word >> 12) + 0.5) * 0x1.0p-52;
}

inline double UniformSequence::Uniform() { return UniformOpen01(Word()); }

/// Two independent standard normals from two words (Box–Muller, both branches). Our own
/// transform, so results do not depend on the standard library's distributions.
inline void StandardNormalPair(std::uint64_t w1, std::uint64_t w2, double& z1, double& z2) {
  const double rho = std::sqrt(-2.0 * std::log(UniformOpen01(w1)));
  const double phi = 2.0 * std::numbers::pi * UniformOpen01(w2);
  z1 = rho * std::cos(phi);
  z2 = rho * std::sin(phi);
}

/// One standard normal from two words (the cosine branch of StandardNormalPair).
inline double StandardNormal(std::uint64_t w1, std::uint64_t w2) {
  double z1, z2;
  StandardNormalPair(w1, w2, z1, z2);
  return z1;
}

namespace rng_internal {

inline constexpr int kZigguratLayers = 128;
struct ZigguratTables {
  double x[kZigguratLayers + 1];  // layer edges, x[0] = V / f(R) (the base), x[1] = R, x[128] = 0
  double ratio[kZigguratLayers];  // x[i+1] / x[i]: below this |u| is inside the next layer
};
ZigguratTables MakeZigguratTables();
inline const ZigguratTables& Ziggurat() {
  static const ZigguratTables kTables = MakeZigguratTables();
  return kTables;
}
/// The draws that fall outside their layer's rectangle: the wedges and the tail.
double ZigguratOutside(std::uint64_t word, const CounterRng& rng, std::uint64_t i, std::uint64_t j, std::uint64_t slot);

}  // namespace rng_internal

/// Standard normal by the ziggurat method (Marsaglia & Tsang 2000, in Doornik's 2005 double
/// form, 128 layers). `word` gives the layer (low 7 bits) and a uniform (top 52 bits); ~99 % of
/// draws end there. The rest need more uniforms: they come from rng.Words(i, j, slot + 1 + n),
/// so the draw is still a pure function of (word, rng, i, j, slot).
/// Inline up to the rectangle test, which ends ~99 % of draws (the LIDAR draws one per return).
inline double ZigguratNormal(std::uint64_t word, const CounterRng& rng, std::uint64_t i, std::uint64_t j,
                             std::uint64_t slot) {
  const rng_internal::ZigguratTables& t = rng_internal::Ziggurat();
  const double u = 2.0 * UniformOpen01(word) - 1.0;  // (−1, 1), from the top 52 bits
  const int layer = static_cast<int>(word & (rng_internal::kZigguratLayers - 1));
  if (std::abs(u) < t.ratio[layer]) return u * t.x[layer];
  return rng_internal::ZigguratOutside(word, rng, i, j, slot);
}

}  // namespace saa::engine
