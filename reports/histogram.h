#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

namespace saa::reports {

/// Fixed-bin histogram with integer counts: merges exactly, quantiles to within a bin. Given a
/// weight other than 1, it also sums each bin's weight (`mass`), and its quantiles are then
/// those of the weighted distribution: an importance-sampled run's values under the nominal
/// model.
struct Histogram {
  double lo = 0.0, width = 1.0;
  bool log10 = false;  ///< bins in log10(x) (x > 0)
  std::vector<std::int64_t> counts;
  std::int64_t underflow = 0, overflow = 0;
  bool weighted = false;
  std::vector<double> mass;  ///< weighted: the sum of weights in each bin
  double underflow_mass = 0.0, overflow_mass = 0.0;

  Histogram() = default;
  Histogram(double lo_, double width_, int bins, bool log = false) : lo(lo_), width(width_), log10(log), counts(bins, 0) {}
  void Add(double x, double weight = 1.0);
  std::int64_t total() const;
  double total_mass() const;  ///< the sum of weights (the count when unweighted)
  /// The q-quantile, interpolated linearly within its bin; NaN when empty. Weighted: of the
  /// weighted distribution, normalised by `normaliser` (default: the total mass).
  double Quantile(double q, double normaliser = 0.0) const;
  nlohmann::ordered_json ToJson() const;
  /// Adds another histogram's counts (and masses); throws std::invalid_argument unless it has
  /// the same bins.
  void Merge(const Histogram& other);
  /// From ToJson()'s object, which must have `like`'s bins; throws std::runtime_error naming
  /// what is wrong.
  static Histogram FromJson(const nlohmann::json& j, const Histogram& like);
};

}  // namespace saa::reports
