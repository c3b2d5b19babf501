#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

#include <Random123/philox.h>

namespace saa::engine {

/// Which consumer a random draw belongs to. Each gets its own stream, so adding a noise source
/// never moves the draws of another (STYLE: randomness).
enum class Stream : std::uint64_t {
  kGeometry = 1,    ///< the sampler's encounter geometry
  kPilot = 2,       ///< pilot-model randomness
  kLidarNoise = 3,  ///< range noise and dropout, indexed by (scan, beam)
};

/// Counter-based random numbers (Random123's Philox4x64-10): the draw at (seed, encounter,
/// stream, i, j) is a pure function of those five numbers. No state, so any encounter, scan or
/// beam can be drawn alone, in any order, on any thread, with the same result.
class CounterRng {
 public:
  CounterRng(std::uint64_t seed, std::uint64_t encounter, Stream stream)
      : key_{{seed, encounter}}, stream_(static_cast<std::uint64_t>(stream)) {}

  /// Four independent 64-bit words for counter (i, j).
  r123::Philox4x64::ctr_type Words(std::uint64_t i, std::uint64_t j) const {
    return r123::Philox4x64()({{stream_, i, j, 0}}, key_);
  }

 private:
  r123::Philox4x64::key_type key_;
  std::uint64_t stream_;
};

/// Uniform on the open interval (0, 1) from the top 53 bits: never 0, so log() is safe.
inline double UniformOpen01(std::uint64_t word) {
  return (static_cast<double>(word >> 11) + 0.5) * 0x1.0p-53;
}

/// Standard normal from two words (Box–Muller, cosine branch). Our own transform, so results do
/// not depend on the standard library's distributions.
inline double StandardNormal(std::uint64_t w1, std::uint64_t w2) {
  return std::sqrt(-2.0 * std::log(UniformOpen01(w1))) * std::cos(2.0 * std::numbers::pi * UniformOpen01(w2));
}

}  // namespace saa::engine
