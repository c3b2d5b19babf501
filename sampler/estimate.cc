#include "sampler/estimate.h"

#include <algorithm>
#include <boost/math/distributions/beta.hpp>
#include <cmath>
#include <cstdio>
#include <deque>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "engine/names.h"
#include "engine/rng.h"

namespace saa::sampler {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kZ95 = 1.959963984540054;
constexpr double kZ95OneSided = 1.6448536269514722;
const double kLogSqrt2Pi = 0.5 * std::log(2.0 * std::numbers::pi);

// Which draw a random word is for: each (seed, run, purpose) is its own stream.
enum Purpose : std::uint64_t { kPoint = 0, kMove = 1, kParent = 2, kMixture = 3 };

std::string Format(const char* fmt, double a, double b = 0.0, double c = 0.0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

bool Active(const std::vector<char>& active, std::size_t i) { return active.empty() || active[i]; }

// Uniforms and standard normals for (seed, run, purpose), in sequence.
class RunDraws {
 public:
  RunDraws(std::uint64_t seed, std::uint64_t run, Purpose purpose) : words_(seed, run, engine::Stream::kEstimator, purpose) {}
  double Uniform() { return words_.Uniform(); }
  double Normal() {
    const std::uint64_t a = words_.Word(), b = words_.Word();
    return engine::StandardNormal(a, b);
  }

 private:
  engine::UniformSequence words_;
};

// A product proposal: independent normals N(mean, sd²) on the continuous coordinates and
// categorical probabilities on the discrete ones. The prior is mean 0, sd 1 and the priors.
struct Proposal {
  std::vector<double> mean, sd;
  std::vector<std::vector<double>> probs;
  std::vector<char> adapted;  // coordinates the screening found to matter (they stay adapted)

  static Proposal Prior(const Space& s) {
    Proposal q;
    q.mean.assign(static_cast<std::size_t>(s.continuous), 0.0);
    q.sd.assign(static_cast<std::size_t>(s.continuous), 1.0);
    q.probs = s.discrete;
    q.adapted.assign(q.mean.size() + q.probs.size(), 0);
    return q;
  }
  StandardPoint Draw(std::uint64_t seed, std::uint64_t run) const {
    RunDraws r(seed, run, kPoint);
    StandardPoint p;
    for (std::size_t i = 0; i < mean.size(); ++i) p.z.push_back(mean[i] + sd[i] * r.Normal());
    for (const std::vector<double>& pr : probs) p.d.push_back(CategoryAt(pr, r.Uniform()));
    return p;
  }
  double LogDensity(const StandardPoint& p, const std::vector<char>& active) const {
    double lq = 0.0;
    for (std::size_t i = 0; i < mean.size(); ++i) {
      if (!Active(active, i)) continue;
      const double t = (p.z[i] - mean[i]) / sd[i];
      lq += -0.5 * t * t - std::log(sd[i]) - kLogSqrt2Pi;
    }
    for (std::size_t j = 0; j < probs.size(); ++j) {
      if (Active(active, mean.size() + j)) lq += std::log(probs[j][static_cast<std::size_t>(p.d[j])]);
    }
    return lq;
  }
};

// The K lowest scores seen (ties: the earlier run first).
class Worst {
 public:
  explicit Worst(int keep) : keep_(static_cast<std::size_t>(std::max(0, keep))) {}
  void Offer(const ScoredRun& r) {
    if (keep_ == 0) return;
    if (kept_.size() == keep_ && !Before(r, kept_.back())) return;
    kept_.insert(std::upper_bound(kept_.begin(), kept_.end(), r, Before), r);
    if (kept_.size() > keep_) kept_.pop_back();
  }
  std::vector<ScoredRun> Take() { return std::move(kept_); }

 private:
  static bool Before(const ScoredRun& a, const ScoredRun& b) {
    return a.score < b.score || (a.score == b.score && a.run < b.run);
  }
  std::size_t keep_;
  std::vector<ScoredRun> kept_;
};

std::vector<Evaluation> Score(const Problem& problem, const std::vector<StandardPoint>& points, std::uint64_t first) {
  std::vector<Evaluation> e = problem.score(points, first);
  if (e.size() != points.size()) throw std::logic_error("the score function returned the wrong number of evaluations");
  for (Evaluation& v : e) {
    if (std::isnan(v.score)) v.score = -kInf;  // unscorable: counted as a failure
  }
  return e;
}

void Validate(const Problem& problem, const EstimateOptions& o) {
  if (!(o.relative_error > 0.0)) throw std::invalid_argument("relative error must be > 0");
  if (o.max_runs == 0) throw std::invalid_argument("the run budget must be > 0");
  if (o.batch < 1 || o.ce_samples < 10 || !(o.ce_rho > 0.0 && o.ce_rho < 1.0) ||
      !(o.ce_smoothing > 0.0 && o.ce_smoothing <= 1.0) || o.ce_max_stages < 1 ||
      !(o.ce_defensive >= 0.0 && o.ce_defensive < 1.0)) {
    throw std::invalid_argument("cross-entropy options out of range");
  }
  if (o.mixture_samples < 10 || !(o.mixture_defensive > 0.0 && o.mixture_defensive < 1.0) || o.mixture_min_elites < 1 ||
      o.mixture_max_components < 1) {
    throw std::invalid_argument("mixture options out of range");
  }
  if (o.ams_particles < 2 || o.ams_kill < 1 || o.ams_kill >= o.ams_particles || o.ams_moves < 1) {
    throw std::invalid_argument("splitting needs particles >= 2, 1 <= kill < particles and moves >= 1");
  }
  for (const std::vector<double>& p : problem.space.discrete) {
    if (p.empty()) throw std::invalid_argument("a discrete coordinate needs at least one category");
  }
}

// ---------------------------------------------------------------------------------------------
// Naive Monte Carlo: Clopper–Pearson exact interval.

Estimate MonteCarlo(const Problem& problem, const EstimateOptions& o) {
  Estimate est;
  Worst worst(o.keep_worst);
  const Proposal prior = Proposal::Prior(problem.space);
  std::uint64_t n = 0, k = 0;
  while (n < o.max_runs) {
    const std::uint64_t b = std::min<std::uint64_t>(static_cast<std::uint64_t>(o.batch), o.max_runs - n);
    std::vector<Evaluation> e;
    std::vector<StandardPoint> points;
    if (problem.score_prior) {
      e = problem.score_prior(n, b);
      if (e.size() != b) throw std::logic_error("the score function returned the wrong number of evaluations");
      for (Evaluation& v : e) {
        if (std::isnan(v.score)) v.score = -kInf;
      }
    } else {
      for (std::uint64_t i = 0; i < b; ++i) points.push_back(prior.Draw(o.seed, n + i));
      e = Score(problem, points, n);
    }
    for (std::uint64_t i = 0; i < b; ++i) {
      const bool fail = e[i].score < 0.0;
      k += fail;
      ScoredRun r{n + i, !points.empty(), points.empty() ? StandardPoint{} : points[i], e[i].score};
      worst.Offer(r);
      est.weights.push_back(1.0);
      est.scores.push_back(e[i].score);
      if (problem.weighted) problem.weighted(n + i, 1.0);
    }
    n += b;
    const double p = static_cast<double>(k) / static_cast<double>(n);
    if (o.progress) o.progress(Format("mc: %.0f runs, %.0f failures, p = %.3g", static_cast<double>(n), static_cast<double>(k), p));
    if (k > 0 && std::sqrt((1.0 - p) / static_cast<double>(k)) <= o.relative_error) {
      est.target_reached = true;
      break;
    }
  }
  est.runs = n, est.failures = k;
  est.p = static_cast<double>(k) / static_cast<double>(n);
  est.std_error = std::sqrt(est.p * (1.0 - est.p) / static_cast<double>(n));
  est.relative_error = k > 0 ? est.std_error / est.p : kInf;
  using boost::math::beta_distribution;
  const double a = 0.025;
  est.ci_lo = k == 0 ? 0.0 : boost::math::ibeta_inv(static_cast<double>(k), static_cast<double>(n - k + 1), a);
  est.ci_hi = k == n ? 1.0 : boost::math::ibeta_inv(static_cast<double>(k + 1), static_cast<double>(n - k), 1.0 - a);
  est.upper95 = k == n ? 1.0 : boost::math::ibeta_inv(static_cast<double>(k + 1), static_cast<double>(n - k), 0.95);
  est.interval =
      "Clopper-Pearson exact binomial interval: the runs are independent draws from p, so its coverage is at least "
      "95 % for any p and any number of runs";
  est.stages.push_back({"mc", n, k, 0.0, 1.0, -1.0, -1.0, -1.0});
  // The exact bound holds with no failure at all: a note, not a warning.
  if (k == 0) est.notes.push_back("no failure in " + std::to_string(n) + " runs: p is only bounded above");
  est.worst = worst.Take();
  return est;
}

// ---------------------------------------------------------------------------------------------
// Cross-entropy importance sampling.

struct Weighted {
  StandardPoint point;
  Evaluation eval;
  double log_w = 0.0;  // log p/q over the active coordinates
};

// Draws n runs from q, or, with `defensive` = α > 0, from the mixture α p + (1 − α) q
// (Hesterberg's defensive importance sampling): its weights p / (α p + (1 − α) q) are at most
// 1/α, so a failure mode q missed is still sampled, at α's rate, with a bounded weight.
std::vector<Weighted> DrawAndScore(const Problem& problem, const Proposal& q, const Proposal& prior, std::uint64_t seed,
                                   std::uint64_t first, std::uint64_t n, double defensive = 0.0) {
  std::vector<StandardPoint> points;
  for (std::uint64_t i = 0; i < n; ++i) {
    const bool from_prior = defensive > 0.0 && RunDraws(seed, first + i, kMixture).Uniform() < defensive;
    points.push_back((from_prior ? prior : q).Draw(seed, first + i));
  }
  const std::vector<Evaluation> e = Score(problem, points, first);
  std::vector<Weighted> out;
  for (std::uint64_t i = 0; i < n; ++i) {
    const double log_ratio = q.LogDensity(points[i], e[i].active) - prior.LogDensity(points[i], e[i].active);  // log q/p
    const double log_w = defensive > 0.0 ? -std::log(defensive + (1.0 - defensive) * std::exp(log_ratio)) : -log_ratio;
    out.push_back({points[i], e[i], log_w});
  }
  return out;
}

// The elite's weights p/q relative to the largest.
std::vector<double> RelativeWeights(const std::vector<const Weighted*>& elite) {
  double max_log_w = -kInf;
  for (const Weighted* w : elite) max_log_w = std::max(max_log_w, w->log_w);
  std::vector<double> w;
  for (const Weighted* e : elite) w.push_back(std::exp(e->log_w - max_log_w));
  return w;
}

// Refits q to the elite samples by weighted maximum likelihood (w: their weights p/q, to scale),
// smoothed.
void Refit(Proposal& q, const std::vector<const Weighted*>& elite, const std::vector<double>& w, const Space& space,
           const EstimateOptions& o) {
  const std::size_t nc = q.mean.size();
  const double a = o.ce_smoothing;
  // Screening: a coordinate stays at the prior until its elite mean or sd differs from the
  // prior's by more than three standard errors at the elite's effective size; from then on it
  // is fitted. In a model of many coordinates most do not matter, and fitting their noise
  // would only make the weights degenerate.
  double ws = 0.0, ws2 = 0.0;
  for (double v : w) ws += v, ws2 += v * v;
  const double n_eff = ws2 > 0.0 ? ws * ws / ws2 : 0.0;
  for (std::size_t i = 0; i < nc; ++i) {
    double sw = 0.0, sz = 0.0;
    int used = 0;
    for (std::size_t e = 0; e < elite.size(); ++e) {
      if (!Active(elite[e]->eval.active, i)) continue;
      sw += w[e], sz += w[e] * elite[e]->point.z[i], ++used;
    }
    if (used < 5 || !(sw > 0.0)) continue;  // too few elites used it: keep what we have
    const double mean = sz / sw;
    double sv = 0.0;
    for (std::size_t e = 0; e < elite.size(); ++e) {
      if (!Active(elite[e]->eval.active, i)) continue;
      const double d = elite[e]->point.z[i] - mean;
      sv += w[e] * d * d;
    }
    const double fitted_sd = std::sqrt(sv / sw);
    const double m_eff = n_eff * used / static_cast<double>(elite.size());
    q.adapted[i] = q.adapted[i] || std::abs(mean) > 3.0 / std::sqrt(m_eff) ||
                   std::abs(fitted_sd - 1.0) > 3.0 / std::sqrt(2.0 * m_eff);
    const bool matters = q.adapted[i];
    const double target_mean = matters ? mean : 0.0, target_sd = matters ? std::max(fitted_sd, o.ce_min_sd) : 1.0;
    q.mean[i] = a * target_mean + (1.0 - a) * q.mean[i];
    q.sd[i] = std::max(a * target_sd + (1.0 - a) * q.sd[i], o.ce_min_sd);
  }
  for (std::size_t j = 0; j < q.probs.size(); ++j) {
    const std::size_t at = nc + j;
    std::vector<double> count(q.probs[j].size(), 0.0);
    double sw = 0.0;
    int used = 0;
    for (std::size_t e = 0; e < elite.size(); ++e) {
      if (!Active(elite[e]->eval.active, at)) continue;
      count[static_cast<std::size_t>(elite[e]->point.d[j])] += w[e], sw += w[e], ++used;
    }
    if (used < 5 || !(sw > 0.0)) continue;
    const std::vector<double>& prior = space.discrete[j];
    // Screening as above: keep the prior unless some category's elite share is three standard
    // errors away from its prior probability.
    const double m_eff = n_eff * used / static_cast<double>(elite.size());
    bool matters = q.adapted[at];
    for (std::size_t c = 0; c < count.size(); ++c) {
      const double se = std::sqrt(std::max(prior[c] * (1.0 - prior[c]), 1e-12) / m_eff);
      matters = matters || std::abs(count[c] / sw - prior[c]) > 3.0 * se;
    }
    q.adapted[at] = matters;
    double total = 0.0;
    for (std::size_t c = 0; c < count.size(); ++c) {
      double v = a * (matters ? count[c] / sw : prior[c]) + (1.0 - a) * q.probs[j][c];
      if (prior[c] > 0.0) v = std::max(v, o.ce_min_prob_ratio * prior[c]);  // support and bounded weights
      if (prior[c] == 0.0) v = 0.0;
      q.probs[j][c] = v, total += v;
    }
    for (double& v : q.probs[j]) v /= total;
  }
}

// ESS and largest share of a set of weights.
std::pair<double, double> EffectiveSize(const std::vector<double>& w) {
  double s = 0.0, s2 = 0.0, mx = 0.0;
  for (double v : w) s += v, s2 += v * v, mx = std::max(mx, v);
  if (!(s > 0.0)) return {0.0, 0.0};
  return {s * s / s2, mx / s};
}

// The sample standard error of a mean of n runs' weights, from their sum and sum of squares.
double SampleStdError(double sum, double sum2, double n) {
  const double p = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - p * p) / std::max(1.0, n - 1.0));
}

// An importance-sampling estimate p with its standard error, and the normal (CLT) interval.
void SetWeightedMean(Estimate& est, double p, double std_error) {
  est.p = p;
  est.std_error = std_error;
  est.relative_error = est.p > 0.0 ? est.std_error / est.p : kInf;
  est.ci_lo = std::max(0.0, est.p - kZ95 * est.std_error);
  est.ci_hi = est.p + kZ95 * est.std_error;
  est.upper95 = est.p + kZ95OneSided * est.std_error;
}

// The warnings of a final stage whose failures are few or carried by a few weights.
void WarnIfDegenerate(Estimate& est, std::uint64_t fails, double ess, double share) {
  if (fails == 0) {
    est.warnings.push_back("no failure in the final stage: the estimate is 0 and its interval says nothing");
  } else if (ess < 20.0 || share > 0.2) {
    est.warnings.push_back(
        Format("unreliable importance sampling: the failures' effective sample size is %.1f and the "
               "largest weight is %.0f %% of their total",
               ess, 100.0 * share));
  }
}

Estimate CrossEntropy(const Problem& problem, const EstimateOptions& o) {
  Estimate est;
  Worst worst(o.keep_worst);
  const Proposal prior = Proposal::Prior(problem.space);
  Proposal q = prior;
  std::uint64_t run = 0;
  bool reached = false;
  double best_gamma = kInf;
  int stalled = 0;  // stages in a row that did not lower the threshold
  const auto n = static_cast<std::uint64_t>(o.ce_samples);
  for (int stage = 0; stage < o.ce_max_stages && !reached && stalled < 2 && run + n <= o.max_runs / 2; ++stage) {
    const std::vector<Weighted> s = DrawAndScore(problem, q, prior, o.seed, run, n);
    std::vector<double> scores;
    std::uint64_t fails = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      scores.push_back(s[i].eval.score);
      fails += s[i].eval.score < 0.0;
      worst.Offer({run + i, true, s[i].point, s[i].eval.score});
    }
    std::vector<double> sorted = scores;
    const auto m = static_cast<std::size_t>(std::ceil(o.ce_rho * static_cast<double>(n))) - 1;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(m), sorted.end());
    double gamma = sorted[m];
    if (gamma < 0.0) gamma = 0.0, reached = true;
    std::vector<const Weighted*> elite;
    std::vector<double> elite_w;
    for (const Weighted& w : s) {
      if (reached ? w.eval.score < 0.0 : w.eval.score <= gamma) elite.push_back(&w), elite_w.push_back(std::exp(w.log_w));
    }
    const auto [ess, share] = EffectiveSize(elite_w);
    est.stages.push_back({"ce", n, fails, gamma, 1.0, ess, share, -1.0});
    if (o.progress) o.progress(Format("ce stage: threshold %.3f m, %.0f failures, elite ESS %.1f", gamma, static_cast<double>(fails), ess));
    Refit(q, elite, RelativeWeights(elite), problem.space, o);
    run += n;
    // A threshold that stops falling means the family cannot get closer (failures of several
    // kinds that no one product proposal covers): further stages would only spend runs.
    stalled = gamma < best_gamma - 0.01 * std::max(1.0, std::abs(best_gamma)) ? 0 : stalled + 1;
    best_gamma = std::min(best_gamma, gamma);
  }
  if (!reached) {
    est.warnings.push_back(stalled >= 2 ? "the cross-entropy threshold stopped falling above score 0: the proposal covers the "
                                          "failures only in part, and the estimate leans on the defensive mixture"
                                        : "the cross-entropy stages did not reach score 0: the proposal may miss failures");
  }

  // The final stage: q fixed, weights p/q, until the target relative error or the budget.
  double sum = 0.0, sum2 = 0.0;
  std::uint64_t final_runs = 0, fails = 0;
  std::vector<double> fail_w;
  while (run < o.max_runs) {
    const std::uint64_t b = std::min<std::uint64_t>(static_cast<std::uint64_t>(o.batch), o.max_runs - run);
    const std::vector<Weighted> s = DrawAndScore(problem, q, prior, o.seed, run, b, o.ce_defensive);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double w = std::exp(s[i].log_w);
      const bool fail = s[i].eval.score < 0.0;
      worst.Offer({run + i, true, s[i].point, s[i].eval.score});
      est.weights.push_back(w);
      est.scores.push_back(s[i].eval.score);
      if (problem.weighted) problem.weighted(run + i, w);
      if (fail) sum += w, sum2 += w * w, ++fails, fail_w.push_back(w);
    }
    run += b, final_runs += b;
    const double nn = static_cast<double>(final_runs);
    const double p = sum / nn;
    const double se = SampleStdError(sum, sum2, nn);
    if (o.progress) o.progress(Format("ce final: %.0f runs, p = %.3g, relative error %.3f", nn, p, p > 0 ? se / p : kInf));
    if (fails >= 10 && p > 0.0 && se / p <= o.relative_error) {
      est.target_reached = true;
      break;
    }
  }
  const double runs = static_cast<double>(std::max<std::uint64_t>(final_runs, 1));
  SetWeightedMean(est, sum / runs, SampleStdError(sum, sum2, runs));
  est.interval =
      "normal (CLT) interval of the final stage's weighted mean: the runs are independent draws from the fixed "
      "defensive mixture of p and q, whose weights are bounded (at most 1/alpha), so their variance is finite";
  const auto [ess, share] = EffectiveSize(fail_w);
  est.stages.push_back({"final", final_runs, fails, 0.0, 1.0, ess, share, -1.0});
  est.runs = run, est.failures = fails;
  WarnIfDegenerate(est, fails, ess, share);
  est.worst = worst.Take();
  return est;
}

// ---------------------------------------------------------------------------------------------
// Mixture importance sampling: cross-entropy stages whose proposal has one component per
// failure mode (Kurtz and Song 2013; Geyer, Papaioannou and Straub 2019), the modes being the
// problem's labels, and the prior kept as a defensive component (Hesterberg 1995; Owen and
// Zhou 2000).

// α p + (1 − α) Σ πₖ qₖ, each qₖ a product proposal fitted to one mode's elite runs.
struct Mixture {
  double defensive = 1.0;  // α; 1 (no components) is the prior itself
  std::vector<Proposal> parts;
  std::vector<double> weights;  // πₖ, summing to 1
  std::vector<int> modes;       // the mode each part was fitted to

  // The component run `run` is drawn from: −1 for the prior.
  int Pick(std::uint64_t seed, std::uint64_t run) const {
    if (parts.empty()) return -1;
    const double u = RunDraws(seed, run, kMixture).Uniform();
    if (u < defensive) return -1;
    const double v = (u - defensive) / (1.0 - defensive);
    double acc = 0.0;
    for (std::size_t k = 0; k + 1 < parts.size(); ++k) {
      acc += weights[k];
      if (v < acc) return static_cast<int>(k);
    }
    return static_cast<int>(parts.size()) - 1;
  }
  // log p/q over the active coordinates: exact, as every component is a product over them.
  double LogWeight(const Proposal& prior, const StandardPoint& x, const std::vector<char>& active) const {
    if (parts.empty()) return 0.0;
    const double lp = prior.LogDensity(x, active);
    std::vector<double> terms{std::log(defensive)};
    for (std::size_t k = 0; k < parts.size(); ++k) {
      terms.push_back(std::log((1.0 - defensive) * weights[k]) + parts[k].LogDensity(x, active) - lp);
    }
    const double mx = *std::max_element(terms.begin(), terms.end());
    double s = 0.0;
    for (double t : terms) s += std::exp(t - mx);
    return -(mx + std::log(s));
  }
};

struct MixtureRun {
  Weighted w;
  int source = -1;  // the component that drew it, −1 the prior
};

std::vector<MixtureRun> DrawMixture(const Problem& problem, const Mixture& q, const Proposal& prior, std::uint64_t seed,
                                    std::uint64_t first, std::uint64_t n) {
  std::vector<StandardPoint> points;
  std::vector<int> sources;
  for (std::uint64_t i = 0; i < n; ++i) {
    const int k = q.Pick(seed, first + i);
    sources.push_back(k);
    points.push_back((k < 0 ? prior : q.parts[static_cast<std::size_t>(k)]).Draw(seed, first + i));
  }
  std::vector<Evaluation> e = Score(problem, points, first);
  std::vector<MixtureRun> out;
  for (std::uint64_t i = 0; i < n; ++i) {
    const double log_w = q.LogWeight(prior, points[i], e[i].active);
    out.push_back({{std::move(points[i]), std::move(e[i]), log_w}, sources[i]});
  }
  return out;
}

std::string ModeName(const Problem& problem, int mode) {
  if (problem.mode_name) return problem.mode_name(mode);
  return mode < 0 ? "unlabelled" : "mode " + std::to_string(mode);
}

// The continuous coordinates whose elite mean or sd differs from the prior's by more than two
// standard errors at the elite's effective size: the ones clustering looks at. Looser than the
// screening of Refit, since a coordinate that matters to one cluster only is diluted by the
// others.
std::vector<std::size_t> ClusterDims(const std::vector<const Weighted*>& elite, const std::vector<double>& w, int continuous) {
  double ws = 0.0, ws2 = 0.0;
  for (double v : w) ws += v, ws2 += v * v;
  const double n_eff = ws2 > 0.0 ? ws * ws / ws2 : 0.0;
  std::vector<std::size_t> dims;
  for (std::size_t i = 0; i < static_cast<std::size_t>(continuous); ++i) {
    double sw = 0.0, sz = 0.0, sz2 = 0.0;
    int used = 0;
    for (std::size_t e = 0; e < elite.size(); ++e) {
      if (!Active(elite[e]->eval.active, i)) continue;
      const double z = elite[e]->point.z[i];
      sw += w[e], sz += w[e] * z, sz2 += w[e] * z * z, ++used;
    }
    if (used < 5 || !(sw > 0.0)) continue;
    const double mean = sz / sw, sd = std::sqrt(std::max(0.0, sz2 / sw - mean * mean));
    const double m_eff = n_eff * used / static_cast<double>(elite.size());
    if (std::abs(mean) > 2.0 / std::sqrt(m_eff) || std::abs(sd - 1.0) > 2.0 / std::sqrt(2.0 * m_eff)) dims.push_back(i);
  }
  return dims;
}

// A mode's elite runs split into clusters: weighted EM of a mixture of diagonal normals over the
// continuous coordinates `dims` (an unused one counts as 0, its prior mean), with 1 to
// `max_clusters` clusters, the number chosen by BIC at the elite's effective size. Returns each
// cluster's responsibility for every run. A collision one mode's object causes can come about in
// several ways (too close at the start, a fast crossing later), which one product proposal
// covers badly.
std::vector<std::vector<double>> Clusters(const std::vector<const Weighted*>& elite, const std::vector<double>& w,
                                          const std::vector<std::size_t>& dims, int max_clusters, int min_size) {
  const std::size_t n = elite.size(), nd = dims.size();
  std::vector<std::vector<double>> one{std::vector<double>(n, 1.0)};
  if (nd == 0 || max_clusters < 2) return one;
  std::vector<std::vector<double>> x(n, std::vector<double>(nd, 0.0));
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t d = 0; d < nd; ++d) {
      if (Active(elite[i]->eval.active, dims[d])) x[i][d] = elite[i]->point.z[dims[d]];
    }
  }
  double ws = 0.0, ws2 = 0.0;
  for (double v : w) ws += v, ws2 += v * v;
  const double n_eff = ws * ws / ws2;
  std::vector<double> u(n);  // weights scaled to sum to the effective size
  for (std::size_t i = 0; i < n; ++i) u[i] = w[i] * n_eff / ws;
  const auto fit = [&](int k, std::vector<std::vector<double>>& r) {
    // Seeds: the weighted mean, then each next the run farthest from the seeds so far.
    std::vector<std::vector<double>> mu(1, std::vector<double>(nd, 0.0));
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t d = 0; d < nd; ++d) mu[0][d] += u[i] * x[i][d] / n_eff;
    }
    const auto dist2 = [&](const std::vector<double>& a, const std::vector<double>& b) {
      double s2 = 0.0;
      for (std::size_t d = 0; d < nd; ++d) s2 += (a[d] - b[d]) * (a[d] - b[d]);
      return s2;
    };
    const std::size_t seeds = k > 1 ? static_cast<std::size_t>(k) + 1 : 1;
    while (mu.size() < seeds) {
      std::size_t far = 0;
      double best = -1.0;
      for (std::size_t i = 0; i < n; ++i) {
        double m = kInf;
        for (const std::vector<double>& c : mu) m = std::min(m, dist2(x[i], c));
        if (m > best) best = m, far = i;
      }
      mu.push_back(x[far]);
    }
    if (k > 1) mu.erase(mu.begin());  // the mean only seeds the first farthest run
    const auto kk = static_cast<std::size_t>(k);
    r.assign(kk, std::vector<double>(n, 0.0));
    for (std::size_t i = 0; i < n; ++i) {  // hard start: the nearest seed
      std::size_t best = 0;
      for (std::size_t c = 1; c < kk; ++c) best = dist2(x[i], mu[c]) < dist2(x[i], mu[best]) ? c : best;
      r[best][i] = 1.0;
    }
    double ll = -kInf;
    for (int iter = 0; iter < 50; ++iter) {
      std::vector<double> pi(kk, 0.0);
      std::vector<std::vector<double>> var(kk, std::vector<double>(nd, 0.0));
      for (std::size_t c = 0; c < kk; ++c) {
        double sc = 0.0;
        std::fill(mu[c].begin(), mu[c].end(), 0.0);
        for (std::size_t i = 0; i < n; ++i) {
          sc += u[i] * r[c][i];
          for (std::size_t d = 0; d < nd; ++d) mu[c][d] += u[i] * r[c][i] * x[i][d];
        }
        pi[c] = sc / n_eff;
        for (std::size_t d = 0; d < nd; ++d) mu[c][d] = sc > 0.0 ? mu[c][d] / sc : 0.0;
        for (std::size_t i = 0; i < n; ++i) {
          for (std::size_t d = 0; d < nd; ++d) var[c][d] += u[i] * r[c][i] * (x[i][d] - mu[c][d]) * (x[i][d] - mu[c][d]);
        }
        for (std::size_t d = 0; d < nd; ++d) var[c][d] = std::max(sc > 0.0 ? var[c][d] / sc : 1.0, 0.01);
      }
      double next = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        std::vector<double> lr(kk);
        for (std::size_t c = 0; c < kk; ++c) {
          lr[c] = pi[c] > 0.0 ? std::log(pi[c]) : -kInf;
          for (std::size_t d = 0; d < nd; ++d) {
            const double t = x[i][d] - mu[c][d];
            lr[c] += -0.5 * t * t / var[c][d] - 0.5 * std::log(var[c][d]) - kLogSqrt2Pi;
          }
        }
        const double mx = *std::max_element(lr.begin(), lr.end());
        double sum = 0.0;
        for (double v : lr) sum += std::exp(v - mx);
        for (std::size_t c = 0; c < kk; ++c) r[c][i] = std::exp(lr[c] - mx) / sum;
        next += u[i] * (mx + std::log(sum));
      }
      if (std::abs(next - ll) < 1e-8 * std::max(1.0, std::abs(next))) {
        ll = next;
        break;
      }
      ll = next;
    }
    for (std::size_t c = 0; c < kk; ++c) {  // every cluster must be a mode of its own size
      double sc = 0.0;
      for (std::size_t i = 0; i < n; ++i) sc += u[i] * r[c][i];
      if (sc < static_cast<double>(min_size)) return kInf;
    }
    const double params = static_cast<double>(k) * 2.0 * static_cast<double>(nd) + static_cast<double>(k - 1);
    return -2.0 * ll + 2.0 * params;
  };
  std::vector<std::vector<double>> best = one, r;
  double best_bic = fit(1, r);
  for (int k = 2; k <= max_clusters; ++k) {
    const double bic = fit(k, r);
    if (bic < best_bic) best_bic = bic, best = r;
  }
  return best;
}

// Fits the next mixture to the runs so far. A mode (label) first seen with enough runs below the
// threshold is split into clusters (Clusters) and gets a component per cluster, fitted by
// weighted maximum likelihood from the prior. From then on the mode keeps that many components:
// each run is shared among them by their densities (an EM step from the previous mixture) and
// each is refitted to its share, so that a cluster whose elite thins out as the threshold falls
// keeps its component rather than merging into another. Each component's weight is its share of
// the elite's mass p/q. Once the threshold has reached 0, a mode with too few failures is fitted
// to its lowest-scoring runs instead.
constexpr std::size_t kMaxClusters = 4;  // components per mode
constexpr int kMinCluster = 3;           // effective runs a cluster needs

Mixture FitMixture(const std::vector<MixtureRun>& pool, double gamma, bool reached, const Mixture& previous,
                   const Proposal& prior, const Space& space, const EstimateOptions& o) {
  std::vector<int> modes;
  std::vector<std::vector<const MixtureRun*>> runs;  // each mode's runs, lowest score first
  for (const MixtureRun& r : pool) {
    const auto at = std::find(modes.begin(), modes.end(), r.w.eval.mode);
    if (at == modes.end()) {
      modes.push_back(r.w.eval.mode);
      runs.emplace_back(1, &r);
    } else {
      runs[static_cast<std::size_t>(at - modes.begin())].push_back(&r);
    }
  }
  const auto min_elites = static_cast<std::size_t>(o.mixture_min_elites);
  // Every fit starts from the prior on the pool of every stage so far: nothing to smooth.
  EstimateOptions fo = o;
  fo.ce_smoothing = 1.0;
  std::vector<std::vector<const Weighted*>> elite(modes.size());
  for (std::size_t m = 0; m < modes.size(); ++m) {
    std::stable_sort(runs[m].begin(), runs[m].end(),
                     [](const MixtureRun* a, const MixtureRun* b) { return a->w.eval.score < b->w.eval.score; });
    for (const MixtureRun* r : runs[m]) {
      const double sc = r->w.eval.score;
      if (reached ? sc < 0.0 : sc <= gamma) elite[m].push_back(&r->w);
    }
    if (elite[m].size() < min_elites && runs[m].size() >= min_elites && std::isfinite(runs[m][0]->w.eval.score)) {
      elite[m].clear();
      for (std::size_t i = 0; i < min_elites; ++i) elite[m].push_back(&runs[m][i]->w);
    }
  }
  // Every run's weight is relative to one scale, so that the modes' masses compare.
  double max_log_w = -kInf;
  for (const std::vector<const Weighted*>& e : elite) {
    for (const Weighted* w : e) max_log_w = std::max(max_log_w, w->log_w);
  }
  struct Fit {
    int mode;
    double mass;
    Proposal q;
  };
  std::vector<Fit> fits;
  for (std::size_t m = 0; m < modes.size(); ++m) {
    std::vector<std::size_t> had;  // the previous mixture's components for this mode
    for (std::size_t k = 0; k < previous.parts.size(); ++k) {
      if (previous.modes[k] == modes[m]) had.push_back(k);
    }
    if (elite[m].size() < min_elites) {
      for (std::size_t k : had) fits.push_back({modes[m], 0.0, previous.parts[k]});  // kept as it was
      continue;
    }
    std::vector<double> w;
    for (const Weighted* e : elite[m]) w.push_back(std::exp(e->log_w - max_log_w));
    std::vector<std::vector<double>> r;
    std::deque<Proposal> born;          // components new to this mode (stable addresses)
    std::vector<const Proposal*> kept;  // what each of r's clusters was, when it was one before
    // The elite clustered afresh: a mode whose elite now shows more clusters than it has
    // components (two failure regions merged while the elite was small) starts over from them.
    r = Clusters(elite[m], w, ClusterDims(elite[m], w, space.continuous), static_cast<int>(kMaxClusters), kMinCluster);
    if (r.size() <= had.size()) {
      // The mode's components so far, and a new one for each cluster of the elite runs that the
      // previous mixture samples no more often than the prior does (p/q ≥ 1): clusters it missed.
      std::vector<const Proposal*> start;
      std::vector<double> start_w;
      for (std::size_t k : had) start.push_back(&previous.parts[k]), start_w.push_back(previous.weights[k]);
      std::vector<const Weighted*> missed;
      std::vector<double> missed_w;
      for (std::size_t i = 0; i < elite[m].size(); ++i) {
        if (previous.LogWeight(prior, elite[m][i]->point, elite[m][i]->eval.active) >= 0.0) {
          missed.push_back(elite[m][i]), missed_w.push_back(w[i]);
        }
      }
      if (missed.size() >= min_elites && had.size() < kMaxClusters) {
        const auto room = static_cast<int>(kMaxClusters - had.size());
        const std::vector<std::size_t> dims = ClusterDims(missed, missed_w, space.continuous);
        for (const std::vector<double>& rc : Clusters(missed, missed_w, dims, room, kMinCluster)) {
          std::vector<double> wc(missed_w.size());
          for (std::size_t i = 0; i < wc.size(); ++i) wc[i] = missed_w[i] * rc[i];
          born.push_back(prior);
          Refit(born.back(), missed, wc, space, fo);
        }
        for (const Proposal& q : born) start.push_back(&q), start_w.push_back(1.0 / static_cast<double>(start.size()));
      }
      r.assign(start.size(), std::vector<double>(elite[m].size(), 0.0));
      for (std::size_t i = 0; i < elite[m].size(); ++i) {
        std::vector<double> lr;
        for (std::size_t k = 0; k < start.size(); ++k) {
          lr.push_back(std::log(start_w[k]) + start[k]->LogDensity(elite[m][i]->point, elite[m][i]->eval.active));
        }
        const double mx = *std::max_element(lr.begin(), lr.end());
        double sum = 0.0;
        for (double v : lr) sum += std::exp(v - mx);
        for (std::size_t c = 0; c < start.size(); ++c) r[c][i] = std::exp(lr[c] - mx) / sum;
      }
      kept.assign(start.begin(), start.end());
    }
    for (std::size_t c = 0; c < r.size(); ++c) {
      std::vector<double> wc(w.size());
      double mass = 0.0, share = 0.0;
      for (std::size_t i = 0; i < w.size(); ++i) {
        wc[i] = w[i] * r[c][i];
        share += r[c][i];
        // Mass below the common threshold only: a mode fitted to its own best runs has none yet.
        const double sc = elite[m][i]->eval.score;
        if (reached ? sc < 0.0 : sc <= gamma) mass += wc[i];
      }
      if (!kept.empty() && share < static_cast<double>(kMinCluster)) {
        fits.push_back({modes[m], mass, *kept[c]});  // too little left to refit: kept as it was
        continue;
      }
      Proposal q = prior;
      Refit(q, elite[m], wc, space, fo);
      fits.push_back({modes[m], mass, std::move(q)});
    }
  }
  // The heaviest first (ties: the smaller label), at most mixture_max_components.
  std::stable_sort(fits.begin(), fits.end(),
                   [](const Fit& a, const Fit& b) { return a.mass > b.mass || (a.mass == b.mass && a.mode < b.mode); });
  if (fits.size() > static_cast<std::size_t>(o.mixture_max_components))
    fits.resize(static_cast<std::size_t>(o.mixture_max_components));
  Mixture next;
  if (fits.empty()) return next;
  double total = 0.0;
  for (const Fit& f : fits) total += f.mass;
  next.defensive = o.mixture_defensive;
  for (Fit& f : fits) {
    // A component's share is its mass, but no less than a fortieth: a mode the sample saw little
    // of may carry more of p than it showed.
    next.weights.push_back(std::max(total > 0.0 ? f.mass / total : 0.0, 0.5 / static_cast<double>(fits.size())));
    next.modes.push_back(f.mode);
    next.parts.push_back(std::move(f.q));
  }
  double sum = 0.0;
  for (double v : next.weights) sum += v;
  for (double& v : next.weights) v /= sum;
  return next;
}

Estimate MixtureSampling(const Problem& problem, const EstimateOptions& o) {
  Estimate est;
  Worst worst(o.keep_worst);
  const Proposal prior = Proposal::Prior(problem.space);
  Mixture q;                     // the prior, until a stage has elite runs
  std::vector<MixtureRun> pool;  // every adaptive stage's runs: each stage's weights represent p
  std::uint64_t run = 0;
  bool reached = false;  // the common threshold has reached 0
  bool settled = false;  // and every mode with a component has failures of its own, or has stalled
  double best_gamma = kInf;
  struct Progress {
    double best = kInf;  // the mode's lowest score so far
    int stalled = 0;     // stages in a row it did not fall
  };
  std::vector<std::pair<int, Progress>> progress;  // per mode
  const auto n = static_cast<std::uint64_t>(o.mixture_samples);
  for (int stage = 0; stage < o.ce_max_stages && !settled && run + n <= o.max_runs / 2; ++stage) {
    const int drawn_components = static_cast<int>(q.parts.size());
    std::vector<MixtureRun> s = DrawMixture(problem, q, prior, o.seed, run, n);
    std::vector<double> scores;
    std::uint64_t fails = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      scores.push_back(s[i].w.eval.score);
      fails += s[i].w.eval.score < 0.0;
      worst.Offer({run + i, true, s[i].w.point, s[i].w.eval.score});
    }
    const auto m = static_cast<std::size_t>(std::ceil(o.ce_rho * static_cast<double>(n))) - 1;
    std::nth_element(scores.begin(), scores.begin() + static_cast<std::ptrdiff_t>(m), scores.end());
    double gamma = std::min(scores[m], best_gamma);  // the threshold never rises
    if (gamma < 0.0 || reached) gamma = 0.0, reached = true;
    for (MixtureRun& r : s) pool.push_back(std::move(r));
    q = FitMixture(pool, gamma, reached, q, prior, problem.space, o);
    EstimateStage st{"mixture", n, fails, gamma, 1.0, -1.0, -1.0, -1.0};
    st.components = drawn_components;
    est.stages.push_back(st);
    if (o.progress) {
      o.progress(Format("mixture stage: threshold %.3f m, %.0f failures, %.0f components next", gamma, static_cast<double>(fails),
                        static_cast<double>(q.parts.size())));
    }
    run += n;
    best_gamma = std::min(best_gamma, gamma);
    // Each mode's own progress: a mode still approaching failure is given more stages, so that
    // the final proposal is fitted to every mode's failures, not to the commonest mode's alone.
    std::vector<std::pair<int, std::pair<double, std::uint64_t>>> now;  // mode: lowest score, failures
    for (const MixtureRun& r : pool) {
      auto it = std::find_if(now.begin(), now.end(), [&](const auto& e) { return e.first == r.w.eval.mode; });
      if (it == now.end()) now.push_back({r.w.eval.mode, {kInf, 0}}), it = now.end() - 1;
      it->second.first = std::min(it->second.first, r.w.eval.score);
      it->second.second += r.w.eval.score < 0.0;
    }
    settled = reached;
    for (const auto& entry : now) {  // (a structured binding cannot be captured in C++20)
      const int mode = entry.first;
      const std::pair<double, std::uint64_t>& stat = entry.second;
      auto it = std::find_if(progress.begin(), progress.end(), [&](const auto& e) { return e.first == mode; });
      if (it == progress.end()) progress.push_back({mode, Progress{}}), it = progress.end() - 1;
      Progress& pr = it->second;
      pr.stalled = stat.first < pr.best - 0.01 * std::max(1.0, std::abs(pr.best)) ? 0 : pr.stalled + 1;
      pr.best = std::min(pr.best, stat.first);
      const bool fitted = std::find(q.modes.begin(), q.modes.end(), mode) != q.modes.end();
      if (fitted && stat.second < static_cast<std::uint64_t>(o.mixture_min_elites) && pr.stalled < 3) settled = false;
    }
  }
  if (!reached) {
    est.warnings.push_back(
        "the mixture's stages did not reach score 0 within their budget: the proposal may miss failures, "
        "and the estimate leans on the defensive component");
  }
  if (q.parts.empty()) q.defensive = 1.0;

  // The final stage: the mixture fixed, weights p/q, until the target relative error or the budget.
  const std::size_t nk = q.parts.size() + 1;  // the prior, then each part
  std::vector<EstimateComponent> comps(nk);
  std::vector<std::vector<double>> comp_fail_w(nk);
  comps[0].mode = -1, comps[0].name = "prior", comps[0].weight = q.parts.empty() ? 1.0 : q.defensive;
  for (std::size_t k = 0; k < q.parts.size(); ++k) {
    comps[k + 1].mode = q.modes[k], comps[k + 1].name = ModeName(problem, q.modes[k]);
    comps[k + 1].weight = (1.0 - q.defensive) * q.weights[k];
  }
  double sum = 0.0, sum2 = 0.0, unfitted = 0.0;  // unfitted: the weight of failures of modes with no component
  std::uint64_t final_runs = 0, fails = 0;
  std::vector<double> fail_w;
  // The model's own failures, those the prior drew in the stages and then in the final stage,
  // weighed under the final proposal. They are draws from p given failure whatever the fit, so
  // their mean weight m estimates E[p/q | failure], and p (m − p) the variance of a final-stage
  // run's weight: an estimate that, unlike the sample variance, does not miss the heavy weights
  // of failures the components rarely draw.
  double model_w = 0.0;
  const auto weigh = [&](double w) { ++est.model_failures, model_w += w, est.model_failures_uncovered += w >= 1.0; };
  for (const MixtureRun& r : pool) {
    if (r.source < 0 && r.w.eval.score < 0.0) weigh(std::exp(q.LogWeight(prior, r.w.point, r.w.eval.active)));
  }
  // The standard error of the mean of n final-stage runs: the larger of the sample's and the
  // model failures' (once there are three of them).
  const auto std_error = [&](double p, double runs) {
    const double sample = SampleStdError(sum, sum2, runs);
    if (est.model_failures < 3) return sample;
    const double m = model_w / static_cast<double>(est.model_failures);
    return std::max(sample, std::sqrt(std::max(0.0, p * (m - p)) / runs));
  };
  while (run < o.max_runs) {
    const std::uint64_t b = std::min<std::uint64_t>(n, o.max_runs - run);
    const std::vector<MixtureRun> s = DrawMixture(problem, q, prior, o.seed, run, b);
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double w = std::exp(s[i].w.log_w);
      const bool fail = s[i].w.eval.score < 0.0;
      const auto k = static_cast<std::size_t>(s[i].source + 1);
      worst.Offer({run + i, true, s[i].w.point, s[i].w.eval.score});
      est.weights.push_back(w);
      est.scores.push_back(s[i].w.eval.score);
      if (problem.weighted) problem.weighted(run + i, w);
      ++comps[k].runs;
      if (fail && s[i].source < 0) weigh(w);
      if (fail) {
        sum += w, sum2 += w * w, ++fails, fail_w.push_back(w);
        ++comps[k].failures, comps[k].failure_share += w, comp_fail_w[k].push_back(w);
        if (std::find(q.modes.begin(), q.modes.end(), s[i].w.eval.mode) == q.modes.end()) unfitted += w;
      }
    }
    run += b, final_runs += b;
    const double nn = static_cast<double>(final_runs);
    const double p = sum / nn;
    const double se = std_error(p, nn);
    if (o.progress) o.progress(Format("mixture final: %.0f runs, p = %.3g, relative error %.3f", nn, p, p > 0 ? se / p : kInf));
    // Stop only once the failures' weights are not carried by a few: their effective sample size
    // is at least the reliability floor, so the standard error itself can be trusted.
    if (fails >= 10 && p > 0.0 && se / p <= o.relative_error && EffectiveSize(fail_w).first >= 20.0) {
      est.target_reached = true;
      break;
    }
  }
  const double runs = static_cast<double>(std::max<std::uint64_t>(final_runs, 1));
  SetWeightedMean(est, sum / runs, std_error(sum / runs, runs));
  est.interval =
      "normal (CLT) interval of the final stage's weighted mean: the runs are independent draws from the fixed mixture "
      "of the prior and the fitted components, whose weights are bounded (at most 1/alpha), so their variance is finite; "
      "the standard error is the larger of the sample's and p (m - p)/n, m the mean weight of the failures the prior "
      "itself drew (once there are three), which sees failures the components rarely draw";
  for (std::size_t k = 0; k < nk; ++k) {
    comps[k].failure_share = sum > 0.0 ? comps[k].failure_share / sum : 0.0;
    comps[k].ess = EffectiveSize(comp_fail_w[k]).first;
  }
  est.components = std::move(comps);
  const auto [ess, share] = EffectiveSize(fail_w);
  EstimateStage fin{"final", final_runs, fails, 0.0, 1.0, ess, share, -1.0};
  fin.components = static_cast<int>(q.parts.size());
  est.stages.push_back(fin);
  est.runs = run, est.failures = fails;
  WarnIfDegenerate(est, fails, ess, share);
  if (est.model_failures > 0) est.model_failure_mean_weight = model_w / static_cast<double>(est.model_failures);
  if (est.model_failures >= 3 && 3 * est.model_failures_uncovered >= est.model_failures) {
    est.warnings.push_back(
        Format("%.0f of the %.0f failures the model itself produced (the prior's draws) lie where the "
               "mixture samples no more often than the model does: its components miss part of p, "
               "and the estimate and its interval may be too low",
               static_cast<double>(est.model_failures_uncovered), static_cast<double>(est.model_failures)));
  }
  // Failures drawn through the prior carry a share near α/(α + (1 − α) q/p) of the estimate
  // where the components cover them: a large share says they do not, whatever the labels.
  const double defensive_share = est.components.front().failure_share;
  if (sum > 0.0 && (defensive_share >= 0.1 || unfitted / sum >= 0.1)) {
    est.warnings.push_back(
        Format("failures the fitted components do not cover carry %.0f %% of the estimate (%.0f %% from "
               "modes with no component): the defensive component keeps it unbiased, but rare, heavy "
               "weights set its variance, and the interval may be too narrow",
               100.0 * std::max(defensive_share, unfitted / sum), 100.0 * unfitted / sum));
  } else if (unfitted > 0.0) {
    est.notes.push_back(
        Format("failures of modes the mixture has no component for carry %.1f %% of the estimate (drawn "
               "through the defensive component)",
               100.0 * unfitted / sum));
  }
  est.worst = worst.Take();
  return est;
}

// ---------------------------------------------------------------------------------------------
// Adaptive multilevel splitting.

struct Particle {
  StandardPoint point;
  Evaluation eval;
};

// One replica: returns p̂ and its relative variance under ideal mixing; false when the budget
// ran out first.
struct Replica {
  bool complete = false;
  double p = 0.0, rel_var = 0.0;
  std::uint64_t below = 0;  // final particles below 0
};

Replica Splitting(const Problem& problem, const EstimateOptions& o, std::uint64_t& run, Worst& worst, Estimate& est,
                  double& rho) {
  Replica out;
  const auto n = static_cast<std::size_t>(o.ams_particles);
  const Proposal prior = Proposal::Prior(problem.space);
  if (run + n > o.max_runs) return out;
  std::vector<Particle> particles(n);
  {
    std::vector<StandardPoint> points;
    for (std::size_t i = 0; i < n; ++i) points.push_back(prior.Draw(o.seed, run + i));
    const std::vector<Evaluation> e = Score(problem, points, run);
    std::uint64_t fails = 0;
    for (std::size_t i = 0; i < n; ++i) {
      particles[i] = {points[i], e[i]};
      worst.Offer({run + i, true, points[i], e[i].score});
      fails += e[i].score < 0.0;
    }
    est.stages.push_back({"ams_initial", n, fails, 0.0, 1.0, -1.0, -1.0, -1.0});
    run += n;
  }
  double log_p = 0.0, rel_var = 0.0;
  const double dn = static_cast<double>(n);
  const int nc = problem.space.continuous;
  for (;;) {
    std::vector<double> scores;
    for (const Particle& pt : particles) scores.push_back(pt.eval.score);
    std::sort(scores.begin(), scores.end(), std::greater<>());
    const double level = scores[static_cast<std::size_t>(o.ams_kill) - 1];
    if (!(level > 0.0)) break;  // the level has reached the failure set: what is below 0 is the last fraction
    std::vector<std::size_t> killed, survivors;
    for (std::size_t i = 0; i < n; ++i) (particles[i].eval.score >= level ? killed : survivors).push_back(i);
    if (survivors.empty()) {  // every particle at one score: nothing to split on
      est.warnings.push_back(Format("splitting stopped: all %.0f particles share the score %.4g", dn, level));
      out.complete = true, out.p = 0.0, out.rel_var = kInf;
      return out;
    }
    const std::uint64_t moves = static_cast<std::uint64_t>(killed.size()) * static_cast<std::uint64_t>(o.ams_moves);
    if (run + moves > o.max_runs) return out;
    const double fraction = static_cast<double>(survivors.size()) / dn;
    log_p += std::log(fraction);
    rel_var += (1.0 - fraction) / (fraction * dn);
    // Clone a survivor, uniformly at random, into each killed slot.
    for (std::size_t j = 0; j < killed.size(); ++j) {
      RunDraws r(o.seed, run + j, kParent);
      const std::size_t pick = std::min(survivors.size() - 1, static_cast<std::size_t>(r.Uniform() * static_cast<double>(survivors.size())));
      particles[killed[j]] = particles[survivors[pick]];
    }
    // Move each clone: preconditioned Crank–Nicolson on z and prior resampling of each discrete
    // coordinate with probability 1 − ρ, both reversible for p; accepted only below the level,
    // so p restricted to {score < level} is invariant.
    std::uint64_t accepted = 0, proposed = 0;
    for (int m = 0; m < o.ams_moves; ++m) {
      std::vector<StandardPoint> proposals;
      for (std::size_t j = 0; j < killed.size(); ++j) {
        RunDraws r(o.seed, run + j, kMove);
        StandardPoint s = particles[killed[j]].point;
        const double step = std::sqrt(1.0 - rho * rho);
        for (int i = 0; i < nc; ++i) s.z[static_cast<std::size_t>(i)] = rho * s.z[static_cast<std::size_t>(i)] + step * r.Normal();
        for (std::size_t d = 0; d < s.d.size(); ++d) {
          const double u = r.Uniform(), v = r.Uniform();
          if (u < 1.0 - rho) s.d[d] = CategoryAt(problem.space.discrete[d], v);
        }
        proposals.push_back(std::move(s));
      }
      const std::vector<Evaluation> e = Score(problem, proposals, run);
      for (std::size_t j = 0; j < killed.size(); ++j) {
        worst.Offer({run + j, true, proposals[j], e[j].score});
        ++proposed;
        if (e[j].score < level) particles[killed[j]] = {std::move(proposals[j]), e[j]}, ++accepted;
      }
      run += killed.size();
    }
    const double acceptance = static_cast<double>(accepted) / static_cast<double>(proposed);
    std::uint64_t fails = 0;
    for (const Particle& pt : particles) fails += pt.eval.score < 0.0;
    est.stages.push_back({"ams_level", moves, fails, level, fraction, -1.0, -1.0, acceptance});
    if (o.progress) {
      o.progress(Format("ams level %.3f m: surviving %.2f, acceptance %.2f", level, fraction, acceptance));
    }
    // Keep the acceptance near a third: larger steps when most are accepted, smaller when few.
    if (acceptance < 0.2) rho = 1.0 - (1.0 - rho) * 0.6;
    if (acceptance > 0.5) rho = std::max(0.0, 1.0 - (1.0 - rho) / 0.6);
  }
  std::uint64_t below = 0;
  for (const Particle& pt : particles) below += pt.eval.score < 0.0;
  const double r = static_cast<double>(below) / dn;
  out.complete = true;
  out.below = below;
  out.p = std::exp(log_p) * r;
  out.rel_var = below > 0 ? rel_var + (1.0 - r) / (r * dn) : kInf;
  return out;
}

Estimate MultilevelSplitting(const Problem& problem, const EstimateOptions& o) {
  Estimate est;
  Worst worst(o.keep_worst);
  std::uint64_t run = 0;
  double rho = 0.8;
  std::vector<Replica> done;
  double mean = 0.0, var = 0.0;
  while (run < o.max_runs) {
    const Replica r = Splitting(problem, o, run, worst, est, rho);
    if (!r.complete) break;
    done.push_back(r);
    // Replicas are independent: the mean of their estimates, with the variance of a mean.
    mean = 0.0, var = 0.0;
    for (const Replica& d : done) mean += d.p / static_cast<double>(done.size());
    bool finite = true;
    for (const Replica& d : done) {
      if (!std::isfinite(d.rel_var)) finite = false;
      var += d.p * d.p * d.rel_var / static_cast<double>(done.size() * done.size());
    }
    if (!finite) var = kInf;
    if (o.progress) {
      o.progress(Format("ams replica %.0f: p = %.3g, relative error %.3f", static_cast<double>(done.size()), mean,
                        mean > 0 ? std::sqrt(var) / mean : kInf));
    }
    if (mean > 0.0 && std::isfinite(var) && std::sqrt(var) / mean <= o.relative_error) {
      est.target_reached = true;
      break;
    }
  }
  est.runs = run;
  for (const Replica& d : done) est.failures += d.below;
  if (done.empty()) {
    est.p = std::numeric_limits<double>::quiet_NaN();
    est.std_error = est.relative_error = kInf;
    est.ci_lo = 0.0, est.ci_hi = 1.0, est.upper95 = 1.0;
    est.warnings.push_back("the run budget ended inside the first splitting replica: no estimate");
  } else {
    est.p = mean;
    est.std_error = std::sqrt(var);
    est.relative_error = mean > 0.0 ? est.std_error / mean : kInf;
    const double s = mean > 0.0 ? std::sqrt(std::log1p(var / (mean * mean))) : kInf;
    est.ci_lo = mean > 0.0 ? mean * std::exp(-kZ95 * s) : 0.0;
    est.ci_hi = mean > 0.0 && std::isfinite(s) ? mean * std::exp(kZ95 * s) : 1.0;
    est.upper95 = mean > 0.0 && std::isfinite(s) ? mean * std::exp(kZ95OneSided * s) : 1.0;
    if (mean == 0.0) est.warnings.push_back("no replica ended with a failure: the estimate is 0");
  }
  est.interval =
      "lognormal interval from the asymptotic variance of splitting, sum over levels of (1 - f)/(f N) with f each "
      "level's surviving fraction (Cerou and Guyader 2007; Brehier et al. 2016), averaged over independent replicas: "
      "valid as N grows when the Metropolis-Hastings moves mix within each level";
  est.worst = worst.Take();
  return est;
}

}  // namespace

int CategoryAt(const std::vector<double>& p, double u) {
  double acc = 0.0;
  int last = 0;
  for (std::size_t c = 0; c < p.size(); ++c) {
    if (p[c] <= 0.0) continue;
    last = static_cast<int>(c);
    acc += p[c];
    if (u < acc) return last;
  }
  return last;
}

Space ModelSpace(const Layout& layout) {
  Space s;
  s.continuous = static_cast<int>(layout.continuous.size());
  for (int i : layout.discrete) s.discrete.push_back(layout.components[static_cast<std::size_t>(i)].prior);
  return s;
}

std::vector<char> ActiveInSpaceOrder(const Layout& layout, const std::vector<char>& active) {
  std::vector<char> out;
  for (int i : layout.continuous) out.push_back(active[static_cast<std::size_t>(i)]);
  for (int i : layout.discrete) out.push_back(active[static_cast<std::size_t>(i)]);
  return out;
}

Estimate RunEstimate(const Problem& problem, const EstimateOptions& options) {
  Validate(problem, options);
  Estimate e;
  switch (options.method) {
    case EstimateMethod::kMc:
      e = MonteCarlo(problem, options);
      break;
    case EstimateMethod::kCe:
      e = CrossEntropy(problem, options);
      break;
    case EstimateMethod::kAms:
      e = MultilevelSplitting(problem, options);
      break;
    case EstimateMethod::kMixture:
      e = MixtureSampling(problem, options);
      break;
  }
  e.method = options.method;
  return e;
}

namespace {
constexpr engine::Names<EstimateMethod, 4> kEstimateMethods({{{EstimateMethod::kMc, "mc"},
                                                              {EstimateMethod::kCe, "ce"},
                                                              {EstimateMethod::kAms, "ams"},
                                                              {EstimateMethod::kMixture, "mixture"}}});
}  // namespace

std::string_view ToString(EstimateMethod m) { return kEstimateMethods.Of(m); }

EstimateMethod EstimateMethodFromName(std::string_view name) {
  if (const auto m = kEstimateMethods.Find(name)) return *m;
  throw std::invalid_argument("\"" + std::string(name) + "\" is not an estimate method; valid: " + kEstimateMethods.Choices());
}

}  // namespace saa::sampler
