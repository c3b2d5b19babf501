#pragma once

// The encounter model as an explicit density. Every random quantity the sampler draws for an
// encounter is a named component of a parameter vector x of fixed length; an encounter is a
// deterministic function of x (and of the noise streams keyed by (seed, k)), and log p(x) is
// exact. Estimators work in standard coordinates s: each continuous component's u = F(x | the
// components before it) mapped to z = Φ⁻¹(u), so under p every z is an independent standard
// normal, and each discrete component's category index.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace saa::sampler {

/// A continuous distribution on [lo, hi]: uniform, or a normal or lognormal truncated to [lo, hi].
/// lo == hi is a fixed value (no component of x's density).
struct Dist {
  double lo = 0.0, hi = 0.0;  ///< the support
  enum class Kind { kUniform, kNormal, kLognormal };
  Kind kind = Kind::kUniform;
  double a = 0.0, b = 0.0;  ///< normal: mean, sd; lognormal: median, sigma of the log

  bool fixed() const { return lo == hi; }
  /// The u-quantile, u ∈ [0, 1]. Uniform: lo + (hi − lo) u, exactly.
  double Quantile(double u) const;
  double Cdf(double x) const;
  /// log f(x); −∞ outside [lo, hi]. 0 for a fixed value at x == lo.
  double LogPdf(double x) const;
  bool operator==(const Dist&) const = default;
};

/// A count: whole numbers lo … hi, uniform when `weights` is empty, else weights[i] for lo + i.
struct CountDist {
  double lo = 0.0, hi = 0.0;
  std::vector<double> weights{};
  bool operator==(const CountDist&) const = default;
};

/// One component of x.
struct Component {
  enum class Type { kContinuous, kDiscrete };
  std::string name;
  Type type = Type::kContinuous;
  std::vector<nlohmann::json> labels;  ///< discrete: each category's value in x's JSON
  std::vector<double> prior;           ///< discrete: each category's probability under p
};

/// The components of a model, in a fixed order.
struct Layout {
  std::vector<Component> components;
  std::vector<int> continuous;  ///< indices of the continuous components, in order (s's z)
  std::vector<int> discrete;    ///< indices of the discrete components, in order (s's d)
  int Index(const std::string& name) const;  ///< −1 when absent
};

/// A point of the encounter model: x's physical values (discrete: the category index), which
/// components the encounter used, and log p(x) over those.
struct ParameterVector {
  std::vector<double> values;
  std::vector<char> active;  ///< inactive components (an unused slot) do not change the encounter
  double log_p = 0.0;
  /// Each continuous component's standard coordinate Φ⁻¹(F(value)); NaN for a discrete or fixed one.
  std::vector<double> z;
};

/// x as JSON: {name: value} in layout order (discrete components by label).
nlohmann::ordered_json ParametersToJson(const Layout& layout, const ParameterVector& x);
/// Reads x from JSON: every component must be present and no other. Values are checked against
/// their support when the encounter is built. Errors are engine::ConfigError at `pointer`.
std::vector<double> ParametersFromJson(const Layout& layout, const nlohmann::json& j, const std::string& file,
                                       const std::string& pointer);

/// A point in standard coordinates: z for the continuous components, d for the discrete ones.
struct StandardPoint {
  std::vector<double> z;
  std::vector<int> d;
  bool operator==(const StandardPoint&) const = default;
};

/// Where the encounter builder gets each component's value.
class Source {
 public:
  virtual ~Source() = default;
  /// Component `index`, distributed as `d` given what was built so far; `stream` names the
  /// random stream the campaign draws it from (engine::Stream).
  virtual double Continuous(int index, const Dist& d, std::uint64_t stream) = 0;
  /// A count (CountDist) or a weighted choice: returns the category index.
  virtual int Count(int index, const CountDist& d, std::uint64_t stream) = 0;
  /// A choice among categories: drawn, it is the number of `cumulative` thresholds ≤ u·total.
  virtual int Choice(int index, const std::vector<double>& cumulative, double total, std::uint64_t stream) = 0;
};

/// Standard normal CDF and quantile (Boost.Math).
double NormalCdf(double z);
double NormalQuantile(double u);

}  // namespace saa::sampler
