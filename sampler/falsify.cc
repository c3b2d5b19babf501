#include "sampler/falsify.h"

#include "engine/names.h"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/rng.h"

namespace saa::sampler {

namespace {

// Draws for instance i (its starting point and, for random, its points), apart from the
// estimators' purposes (0 … 3) of the same stream.
constexpr std::uint64_t kFalsifyPurpose = 16;

bool Before(const FalsifyEvaluation& a, const FalsifyEvaluation& b) {
  return a.value.objective < b.value.objective || (a.value.objective == b.value.objective && a.run < b.run);
}

// One instance's serial search: every evaluation in order.
struct Instance {
  const Space* space = nullptr;
  const FalsifyObjective* objective = nullptr;
  int index = 0;
  std::uint64_t first_run = 0, budget = 0;
  std::vector<FalsifyEvaluation> evaluations;
  bool by_prior = false;  // random: uniform points of the box are draws from p

  double Evaluate(const double* u) {
    if (evaluations.size() >= budget) return HUGE_VAL;  // NLopt may ask once more than maxeval
    const std::size_t d = static_cast<std::size_t>(space->continuous) + space->discrete.size();
    FalsifyEvaluation e;
    e.run = first_run + evaluations.size();
    e.instance = index;
    e.point = FromUnitBox(*space, std::vector<double>(u, u + d), by_prior);
    e.value = (*objective)(e.point, e.run);
    evaluations.push_back(std::move(e));
    const double v = evaluations.back().value.objective;
    return std::isfinite(v) ? v : (v < 0 ? -1e300 : 1e300);
  }
};

double Callback(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  (void)grad;  // derivative-free methods only
  return static_cast<Instance*>(data)->Evaluate(x);
}

nlopt_algorithm Algorithm(FalsifyMethod method) {
  switch (method) {
    case FalsifyMethod::kCrs2:
      return NLOPT_GN_CRS2_LM;
    case FalsifyMethod::kIsres:
      return NLOPT_GN_ISRES;
    case FalsifyMethod::kDirect:
      return NLOPT_GN_DIRECT_L;
    case FalsifyMethod::kMlsl:
      return NLOPT_G_MLSL_LDS;
    case FalsifyMethod::kRandom:
      break;
  }
  throw std::logic_error("no NLopt algorithm for the method " + std::string(ToString(method)));
}

constexpr engine::Names<FalsifyMethod, 5> kFalsifyMethods({{{FalsifyMethod::kCrs2, "crs2"},
                                                             {FalsifyMethod::kIsres, "isres"},
                                                             {FalsifyMethod::kMlsl, "mlsl"},
                                                             {FalsifyMethod::kDirect, "direct"},
                                                             {FalsifyMethod::kRandom, "random"}}});

void RunInstance(Instance& in, const FalsifyOptions& o) {
  const unsigned d = static_cast<unsigned>(in.space->continuous + static_cast<int>(in.space->discrete.size()));
  engine::UniformSequence draws(o.seed, static_cast<std::uint64_t>(in.index), engine::Stream::kEstimator, kFalsifyPurpose);
  std::vector<double> u(d);
  for (double& v : u) v = draws.Uniform();
  if (o.method == FalsifyMethod::kRandom || d == 0) {
    // Uniform points of the box mapped by the prior: draws from p, the baseline to beat.
    in.by_prior = true;
    in.Evaluate(u.data());
    while (in.evaluations.size() < in.budget) {
      for (double& v : u) v = draws.Uniform();
      in.Evaluate(u.data());
    }
    return;
  }
  // NLopt's stochastic methods draw from a thread-local generator: seed it for this instance.
  nlopt_srand(static_cast<unsigned long>(o.seed * 1000003ULL + static_cast<std::uint64_t>(in.index)));
  nlopt_opt opt = nlopt_create(Algorithm(o.method), d);
  nlopt_opt local = nullptr;
  if (!opt) throw std::runtime_error("NLopt could not create " + std::string(ToString(o.method)));
  const std::vector<double> lo(d, 0.0), hi(d, 1.0);
  nlopt_set_lower_bounds(opt, lo.data());
  nlopt_set_upper_bounds(opt, hi.data());
  nlopt_set_min_objective(opt, Callback, &in);
  nlopt_set_maxeval(opt, static_cast<int>(std::min<std::uint64_t>(in.budget, 1u << 30)));
  if (o.method == FalsifyMethod::kCrs2 || o.method == FalsifyMethod::kIsres) {
    // The default populations (10 and 20 × (d + 1)) would spend a small budget on the first
    // generation alone; 2 (d + 1), at least 20, leaves room to converge.
    nlopt_set_population(opt, static_cast<unsigned>(std::max<unsigned>(20, 2 * (d + 1))));
  }
  if (o.method == FalsifyMethod::kMlsl) {
    local = nlopt_create(NLOPT_LN_BOBYQA, d);
    nlopt_set_xtol_rel(local, 1e-4);
    nlopt_set_maxeval(local, static_cast<int>(std::max<std::uint64_t>(4 * (d + 1), in.budget / 10)));
    nlopt_set_local_optimizer(opt, local);
  }
  double best = 0.0;
  nlopt_optimize(opt, u.data(), &best);  // any stop (budget, tolerance) ends the instance
  nlopt_destroy(opt);
  if (local) nlopt_destroy(local);
}

// A curve of n points cut to about 200: every step-th point (step set here), and the last.
std::vector<double> Thinned(const std::vector<double>& curve, std::uint64_t& step) {
  step = std::max<std::uint64_t>(1, (curve.size() + 199) / 200);
  std::vector<double> out;
  for (std::size_t i = step - 1; i < curve.size(); i += step) out.push_back(curve[i]);
  if (!curve.empty() && (curve.size() % step) != 0) out.push_back(curve.back());
  return out;
}

}  // namespace

StandardPoint FromUnitBox(const Space& space, const std::vector<double>& u, bool by_prior) {
  StandardPoint s;
  for (int i = 0; i < space.continuous; ++i) {
    const double v = std::clamp(u[static_cast<std::size_t>(i)], 1e-12, 1.0 - 1e-12);  // z finite
    s.z.push_back(NormalQuantile(v));
  }
  for (std::size_t j = 0; j < space.discrete.size(); ++j) {
    const double v = u[static_cast<std::size_t>(space.continuous) + j];
    const std::vector<double>& p = space.discrete[j];
    if (by_prior) {
      s.d.push_back(CategoryAt(p, v));
      continue;
    }
    std::vector<double> equal(p.size(), 0.0);
    const double positive = static_cast<double>(std::count_if(p.begin(), p.end(), [](double q) { return q > 0.0; }));
    for (std::size_t c = 0; c < p.size(); ++c) equal[c] = p[c] > 0.0 ? 1.0 / positive : 0.0;
    s.d.push_back(CategoryAt(equal, v));
  }
  return s;
}

std::string_view ToString(FalsifyMethod m) { return kFalsifyMethods.Of(m); }

FalsifyMethod FalsifyMethodFromName(std::string_view name) {
  if (const auto m = kFalsifyMethods.Find(name)) return *m;
  throw std::invalid_argument("\"" + std::string(name) + "\" is not a falsification method; valid: " + kFalsifyMethods.Choices());
}

FalsifyResult Falsify(const Space& space, const FalsifyObjective& objective, const FalsifyOptions& o, int threads) {
  if (o.budget == 0) throw std::invalid_argument("the budget must be > 0");
  if (o.starts < 1) throw std::invalid_argument("starts must be >= 1");
  const int starts = o.method == FalsifyMethod::kDirect ? 1 : static_cast<int>(std::min<std::uint64_t>(o.starts, o.budget));
  const std::uint64_t per = (o.budget + static_cast<std::uint64_t>(starts) - 1) / static_cast<std::uint64_t>(starts);
  std::vector<Instance> instances(static_cast<std::size_t>(starts));
  for (int i = 0; i < starts; ++i) {
    Instance& in = instances[static_cast<std::size_t>(i)];
    in.space = &space, in.objective = &objective, in.index = i;
    in.first_run = static_cast<std::uint64_t>(i) * per;
    in.budget = std::min(per, o.budget - in.first_run);
  }
  std::vector<std::string> errors(instances.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(std::max(1, threads))
  for (int i = 0; i < starts; ++i) {
    try {
      RunInstance(instances[static_cast<std::size_t>(i)], o);
    } catch (const std::exception& e) {
      errors[static_cast<std::size_t>(i)] = e.what();
    }
  }
  for (const std::string& e : errors) {
    if (!e.empty()) throw std::runtime_error(e);
  }
  FalsifyResult r;
  r.method = o.method;
  r.starts = starts;
  std::vector<FalsifyEvaluation> all;
  std::size_t longest = 0;
  for (const Instance& in : instances) longest = std::max(longest, in.evaluations.size());
  double best = std::numeric_limits<double>::infinity();
  std::uint64_t t = 0;
  std::vector<double> curve;
  for (std::size_t j = 0; j < longest; ++j) {
    for (const Instance& in : instances) {
      if (j >= in.evaluations.size()) continue;
      best = std::min(best, in.evaluations[j].value.objective);
      curve.push_back(best);
      all.push_back(in.evaluations[j]);
      ++t;
    }
  }
  r.runs = t;
  r.curve = Thinned(curve, r.curve_step);
  for (const Instance& in : instances) {
    std::vector<double> own;
    double own_best = std::numeric_limits<double>::infinity();
    for (const FalsifyEvaluation& e : in.evaluations) own.push_back(own_best = std::min(own_best, e.value.objective));
    FalsifyResult::InstanceCurve ic;
    ic.evaluations = own.size();
    ic.best = Thinned(own, ic.step);
    r.instance_curves.push_back(std::move(ic));
  }
  const std::size_t keep = std::min(all.size(), static_cast<std::size_t>(std::max(0, o.keep)));
  std::partial_sort(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(keep), all.end(), Before);
  all.resize(keep);
  r.worst = std::move(all);
  return r;
}

}  // namespace saa::sampler
