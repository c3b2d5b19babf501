#pragma once

// Falsification: search the encounter model's parameters for the encounter that comes closest
// to, or furthest into, a failure. The search space is the unit box u ∈ [0, 1]^D of the
// model's standard coordinates (sampler/estimate.h's Space): a continuous coordinate is
// z = Φ⁻¹(u), a discrete one the category whose prior CDF first exceeds u (a piecewise-constant
// relaxation, so a global optimiser over the box searches the discrete choices too). Every
// point of the box is in the model's support, and a uniform draw from the box is a draw from p.
//
// NLopt's global methods are serial: each calls the objective one point at a time. The search
// runs `starts` independent instances, each serial and seeded by (seed, instance), spread over
// the threads; an instance's evaluations depend only on its own seed, so the result is the
// same for any thread count.

#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "sampler/estimate.h"

namespace saa::sampler {

/// The search: NLopt's CRS2 with local mutation, ISRES, MLSL (with BOBYQA locally) or DIRECT-L,
/// or uniform draws from p, the baseline to beat.
enum class FalsifyMethod { kCrs2, kIsres, kMlsl, kDirect, kRandom };
/// "crs2", "isres", "mlsl", "direct" or "random": the names the command line and reports use.
std::string_view ToString(FalsifyMethod m);
/// The method of that name; throws std::invalid_argument naming the choices for any other.
FalsifyMethod FalsifyMethodFromName(std::string_view name);

struct FalsifyOptions {
  FalsifyMethod method = FalsifyMethod::kCrs2;
  std::uint64_t budget = 2000;  ///< evaluations in all, split evenly over the instances
  std::uint64_t seed = 1;
  int starts = 4;  ///< independent instances (direct, being deterministic, runs one)
  int keep = 10;
  /// Points below this log p(x) pay `density_penalty` per nat in the objective, so the search
  /// stays among plausible encounters.
  double min_log_density = -std::numeric_limits<double>::infinity();
  double density_penalty = 0.5;
};

/// What the objective returns for a point: the value minimised, the score behind it (for a
/// differential search, the first avoider's), and log p of the point.
struct FalsifyValue {
  double objective = 0.0;
  double score = 0.0;
  double log_p = 0.0;
  std::vector<double> scores;  ///< every avoider's score (differential: A then B)
};

/// Evaluates point `s` as evaluation `run`. Called from several threads at once.
using FalsifyObjective = std::function<FalsifyValue(const StandardPoint& s, std::uint64_t run)>;

struct FalsifyEvaluation {
  std::uint64_t run = 0;  ///< instance × evaluations per instance + its index in the instance
  int instance = 0;
  StandardPoint point;
  FalsifyValue value;
};

struct FalsifyResult {
  FalsifyMethod method = FalsifyMethod::kCrs2;
  std::uint64_t runs = 0;
  int starts = 1;
  std::vector<FalsifyEvaluation> worst;  ///< lowest objective first (ties: earlier run)
  /// The best objective after each evaluation, the instances' evaluations interleaved (the
  /// first of each instance, then the second of each, …), every `curve_step` evaluations.
  std::vector<double> curve;
  std::uint64_t curve_step = 1;
  /// Each instance's own curve: its best objective after each of its evaluations, every
  /// `step` of them (at most about 200 points, the last evaluation always among them).
  struct InstanceCurve {
    std::uint64_t evaluations = 0, step = 1;
    std::vector<double> best;
  };
  std::vector<InstanceCurve> instance_curves;  ///< by instance
};

/// The unit box point's standard coordinates: discrete categories by equal shares, or, with
/// `by_prior`, by the prior's CDF (then a uniform u is a draw from p).
StandardPoint FromUnitBox(const Space& space, const std::vector<double>& u, bool by_prior = false);

/// Throws std::invalid_argument for bad options (before any evaluation).
FalsifyResult Falsify(const Space& space, const FalsifyObjective& objective, const FalsifyOptions& options, int threads);

}  // namespace saa::sampler
