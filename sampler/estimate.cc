#include "sampler/estimate.h"

#include "engine/names.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

#include <boost/math/distributions/beta.hpp>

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

// Refits q to the elite samples by weighted maximum likelihood (weights p/q), smoothed.
void Refit(Proposal& q, const std::vector<const Weighted*>& elite, const Space& space, const EstimateOptions& o) {
  const std::size_t nc = q.mean.size();
  double max_log_w = -kInf;
  for (const Weighted* w : elite) max_log_w = std::max(max_log_w, w->log_w);
  std::vector<double> w;
  for (const Weighted* e : elite) w.push_back(std::exp(e->log_w - max_log_w));  // relative weights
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
    Refit(q, elite, problem.space, o);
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
    const double se = std::sqrt(std::max(0.0, sum2 / nn - p * p) / std::max(1.0, nn - 1.0));
    if (o.progress) o.progress(Format("ce final: %.0f runs, p = %.3g, relative error %.3f", nn, p, p > 0 ? se / p : kInf));
    if (fails >= 10 && p > 0.0 && se / p <= o.relative_error) {
      est.target_reached = true;
      break;
    }
  }
  const double nn = static_cast<double>(std::max<std::uint64_t>(final_runs, 1));
  est.p = sum / nn;
  est.std_error = std::sqrt(std::max(0.0, sum2 / nn - est.p * est.p) / std::max(1.0, nn - 1.0));
  est.relative_error = est.p > 0.0 ? est.std_error / est.p : kInf;
  est.ci_lo = std::max(0.0, est.p - kZ95 * est.std_error);
  est.ci_hi = est.p + kZ95 * est.std_error;
  est.upper95 = est.p + kZ95OneSided * est.std_error;
  est.interval =
      "normal (CLT) interval of the final stage's weighted mean: the runs are independent draws from the fixed "
      "defensive mixture of p and q, whose weights are bounded (at most 1/alpha), so their variance is finite";
  const auto [ess, share] = EffectiveSize(fail_w);
  est.stages.push_back({"final", final_runs, fails, 0.0, 1.0, ess, share, -1.0});
  est.runs = run, est.failures = fails;
  if (fails == 0) {
    est.warnings.push_back("no failure in the final stage: the estimate is 0 and its interval says nothing");
  } else if (ess < 20.0 || share > 0.2) {
    est.warnings.push_back(Format("unreliable importance sampling: the failures' effective sample size is %.1f and the "
                                  "largest weight is %.0f %% of their total",
                                  ess, 100.0 * share));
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
  }
  e.method = options.method;
  return e;
}

namespace {
constexpr engine::Names<EstimateMethod, 3> kEstimateMethods(
    {{{EstimateMethod::kMc, "mc"}, {EstimateMethod::kCe, "ce"}, {EstimateMethod::kAms, "ams"}}});
}  // namespace

std::string_view ToString(EstimateMethod m) { return kEstimateMethods.Of(m); }

EstimateMethod EstimateMethodFromName(std::string_view name) {
  if (const auto m = kEstimateMethods.Find(name)) return *m;
  throw std::invalid_argument("\"" + std::string(name) + "\" is not an estimate method; valid: " + kEstimateMethods.Choices());
}

}  // namespace saa::sampler
