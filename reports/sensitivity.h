#pragma once

// Which of the encounter model's components drive an avoider's collisions (docs/failures.md,
// "Sensitivity"): per component, the distribution of its standard coordinate over the runs that
// count as collisions, against its distribution over every run. Sums that merge exactly and take
// a weight per run, as the rest of an aggregate does.

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "reports/statistics.h"
#include "sampler/model.h"

namespace saa::reports {

/// Weighted moments of a continuous component's standard coordinate z.
struct Moments {
  std::uint64_t runs = 0;
  ExactSum weight, z, z2;  ///< Σw, Σw z, Σw z²
  void Add(double value, double w);
  void Merge(const Moments& o);
  double Mean() const;
  double Sd() const;
};

/// One component: continuous (moments of z) or discrete (weight per category), over every run
/// that used it and over those that count as collisions.
struct ComponentSensitivity {
  bool discrete = false;
  Moments all, failed;
  std::vector<std::uint64_t> runs_in, failed_in;  ///< discrete: runs per category
  std::vector<ExactSum> weight_in, failed_weight_in;
  void Merge(const ComponentSensitivity& o);
  /// How far the failure-conditional distribution lies from the distribution over every run,
  /// as a Kullback–Leibler divergence (nats): continuous, of their normal fits; discrete, of
  /// their category shares. NaN with fewer than kMinFailingRuns failing runs.
  double Distance() const;
  static constexpr std::uint64_t kMinFailingRuns = 10;
};

struct SensitivityAggregate {
  std::map<std::string, ComponentSensitivity> components;  ///< by the model's component name
  /// Adds a run of the encounter at x (sampler/model.h) of `layout`; only the components the
  /// encounter used count.
  void Add(const sampler::Layout& layout, const sampler::ParameterVector& x, bool counted, double weight);
  void Merge(const SensitivityAggregate& o);
};

/// "sensitivity": the components ranked by Distance() (the first `top`), each with its runs,
/// its failing runs, the failing runs' mean shift and sd ratio of z (continuous) or the category
/// shares (discrete), and "sums" to merge by.
nlohmann::ordered_json SensitivityJson(const SensitivityAggregate& s, std::size_t top = 10);
/// From SensitivityJson's object (its sums); throws std::runtime_error "POINTER: reason".
SensitivityAggregate SensitivityFromJson(const nlohmann::json& j, const std::string& at);

}  // namespace saa::reports
