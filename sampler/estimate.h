#pragma once

// Rare-event estimators of P(score < 0) for x ~ p, written for any black-box score over the
// standard coordinates of sampler/model.h (n standard normals and some discrete coordinates
// with prior probabilities): naive Monte Carlo, cross-entropy importance sampling, adaptive
// multilevel splitting, and importance sampling from a mixture with one component per failure
// mode. Every random draw is keyed by (seed, run), runs are numbered in the
// order the algorithm asks for them, and batches are scored by the caller (in parallel), so an
// estimate is the same for any thread count.

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "sampler/model.h"

namespace saa::sampler {

/// The space searched: `continuous` standard-normal coordinates, then discrete ones.
struct Space {
  int continuous = 0;
  std::vector<std::vector<double>> discrete;  ///< each discrete coordinate's prior probabilities
};

/// The category of `probabilities` a uniform u falls in by their running sum; never one of
/// probability 0 (rounding could otherwise land on a trailing one).
int CategoryAt(const std::vector<double>& probabilities, double u);

/// The estimators' space for a model: its continuous components, then its discrete ones with
/// their priors (Layout order within each).
Space ModelSpace(const Layout& layout);
/// A parameter vector's used components (ParameterVector::active) in that space's order.
std::vector<char> ActiveInSpaceOrder(const Layout& layout, const std::vector<char>& active);

/// One scored run. `active` marks the coordinates (continuous first, then discrete) the score
/// depended on; empty means all. A failure is score < 0; a run that could not be scored (a
/// diverged simulation) has score −∞ and counts as a failure.
struct Evaluation {
  double score = 0.0;
  std::vector<char> active;
  /// Which failure mode the run came closest to, as the problem labels them (an encounter:
  /// the slot of the object that came closest); −1 when the problem does not say. The mixture
  /// method fits one proposal component per label.
  int mode = -1;
};

struct Problem {
  Space space;
  /// Scores points[i] as run first_run + i.
  std::function<std::vector<Evaluation>(const std::vector<StandardPoint>& points, std::uint64_t first_run)> score;
  /// Optional, for mc: scores runs first_run … first_run + n − 1 drawn from p by the problem
  /// itself (a campaign's own encounters). Without it mc draws standard points.
  std::function<std::vector<Evaluation>(std::uint64_t first_run, std::uint64_t n)> score_prior;
  /// Optional: told, right after each batch of the runs that estimate p is scored (mc's runs,
  /// ce's final stage), each run's importance weight p/q (1 for mc).
  std::function<void(std::uint64_t run, double weight)> weighted;
  /// Optional: a mode label (Evaluation::mode) as a reader should see it ("moving[1]").
  std::function<std::string(int mode)> mode_name;
};

/// How p is estimated: naive Monte Carlo, cross-entropy importance sampling, adaptive
/// multilevel splitting, or mixture importance sampling.
enum class EstimateMethod { kMc, kCe, kAms, kMixture };
/// "mc", "ce", "ams" or "mixture": the names the command line and reports use.
std::string_view ToString(EstimateMethod m);
/// The method of that name; throws std::invalid_argument naming the choices for any other.
EstimateMethod EstimateMethodFromName(std::string_view name);

struct EstimateOptions {
  EstimateMethod method = EstimateMethod::kMc;
  double relative_error = 0.2;
  std::uint64_t max_runs = 100000;
  std::uint64_t seed = 1;
  int batch = 500;  ///< mc and the final ce stage score this many runs between stopping checks
  // Cross-entropy.
  int ce_samples = 1000;      ///< runs per adaptive stage
  double ce_rho = 0.1;        ///< elite fraction
  double ce_smoothing = 0.7;  ///< weight of the new fit against the old proposal
  int ce_max_stages = 12;
  double ce_min_sd = 0.75;       ///< proposal sd floor: above 1/√2 keeps the weights' variance finite
  double ce_min_prob_ratio = 0.1;  ///< discrete proposal ≥ this × prior: bounded weights
  /// The final stage draws from α p + (1 − α) q: weights at most 1/α, and failure modes q
  /// missed are still sampled (defensive importance sampling, Hesterberg 1995).
  double ce_defensive = 0.1;
  // Adaptive multilevel splitting.
  int ams_particles = 200;
  int ams_kill = 20;   ///< particles killed per level (more with ties)
  int ams_moves = 5;   ///< Metropolis–Hastings moves per clone per level
  // Mixture importance sampling (cross-entropy stages with one component per failure mode).
  int mixture_samples = 400;        ///< runs per stage, the final stage's batches included
  double mixture_defensive = 0.2;   ///< the prior's share of every stage's proposal: weights ≤ 1/this
  int mixture_min_elites = 5;       ///< a mode gets a component once it has this many elite runs
  int mixture_max_components = 12;  ///< at most this many components besides the prior
  int keep_worst = 10;
  /// Called after each stage or batch with a line for a person.
  std::function<void(const std::string&)> progress;
};

/// A scored run kept for the report: the point (absent for mc's own draws) and its run.
struct ScoredRun {
  std::uint64_t run = 0;
  bool has_point = false;
  StandardPoint point;
  double score = 0.0;
};

struct EstimateStage {
  std::string kind;  ///< "mc", "ce", "mixture", "final", "ams_initial", "ams_level"
  std::uint64_t runs = 0;
  std::uint64_t failures = 0;
  double threshold = 0.0;  ///< ce: the elite threshold; ams: the level
  double fraction = 1.0;   ///< ams: the level's surviving fraction
  double ess = -1.0;       ///< importance sampling: effective sample size of the failures' weights
  double max_weight_share = -1.0;
  double acceptance = -1.0;  ///< ams: MH acceptance rate at this level
  int components = -1;       ///< mixture: components the stage drew from, besides the prior
};

/// One component of a mixture proposal, as the final stage used it: the prior's (the
/// defensive component, mode −1) comes first.
struct EstimateComponent {
  int mode = -1;
  std::string name;                      ///< the mode's name, "prior" for the defensive component
  double weight = 0.0;                   ///< its share of the proposal
  std::uint64_t runs = 0, failures = 0;  ///< final-stage runs it drew, and failures among them
  double failure_share = 0.0;            ///< its failures' share of the estimate (of their weights' sum)
  double ess = 0.0;                      ///< effective sample size of its failures' weights
};

struct Estimate {
  EstimateMethod method = EstimateMethod::kMc;
  double p = 0.0, std_error = 0.0, relative_error = 0.0;
  double ci_lo = 0.0, ci_hi = 0.0;
  double upper95 = 1.0;  ///< one-sided 95 % upper bound, of the same kind as the interval (for gates)
  std::string interval;  ///< which interval, and why it is valid
  std::uint64_t runs = 0, failures = 0;
  bool target_reached = false;
  std::vector<EstimateStage> stages;
  std::vector<ScoredRun> worst;  ///< lowest scores first
  std::vector<std::string> warnings;  ///< an estimate that may be unreliable says why
  std::vector<std::string> notes;     ///< what a reader should know that leaves the bound valid
  /// Final importance-sampling stage (ce) or plain draws (mc): every run's weight and score, for
  /// the weighted distributions of the nominal model. Empty for ams.
  std::vector<double> weights, scores;
  /// mixture: the final proposal's components, the prior's first.
  std::vector<EstimateComponent> components;
  /// mixture: the failures the prior itself drew, in every stage, and their mean weight p/q
  /// under the final proposal. They are draws of the model's own failures, so the mean weight
  /// estimates E[p/q | failure]: a final-stage run is worth about 1/mean_weight Monte Carlo runs.
  /// The mean is −1 when the prior drew none.
  std::uint64_t model_failures = 0;
  double model_failure_mean_weight = -1.0;
  std::uint64_t model_failures_uncovered = 0;  ///< of those, where q ≤ p (weight ≥ 1)
};

/// Throws std::invalid_argument for options that make no sense (checked before any run).
Estimate RunEstimate(const Problem& problem, const EstimateOptions& options);

}  // namespace saa::sampler
