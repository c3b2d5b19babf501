#include "avoiders/guidance.h"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "engine/angles.h"

namespace saa::avoiders {

using engine::SolveStatus;
using engine::settings::Between;
using engine::settings::Gt;
using engine::settings::SettingsReader;

namespace {
constexpr double kPi = std::numbers::pi;
}

GuidanceConfig GuidanceFromJson(SettingsReader r) {
  GuidanceConfig c;
  r.Number("zeta_over_eta", c.zeta_over_eta, Gt(0.0), "ζ/η of Eq. 26, calibrated on the paper's timeline");
  r.Number("eta", c.eta, Gt(0.0), "η of Eq. 26; ζ = η · ζ/η");
  r.Enum("psi0", c.psi0, {{"current_yaw", GuidanceConfig::Psi0::kCurrentYaw}, {"onset_yaw", GuidanceConfig::Psi0::kOnsetYaw}},
         "centre of the ψ box: the current yaw or the yaw when AVOID began");
  r.Enum("urgency", c.urgency, {{"none", GuidanceConfig::Urgency::kNone}, {"inverse_ttc", GuidanceConfig::Urgency::kInverseTtc}},
         "\"inverse_ttc\" multiplies a threat's weights by τ/TTC, clamped to [1, 10]");
  r.Enum("solver", c.solver, {{"nlopt", GuidanceConfig::Solver::kNlopt}, {"exact", GuidanceConfig::Solver::kExact}},
         "\"nlopt\": SLSQP on each smooth piece; \"exact\": each piece's maximum in closed form");
  r.Number("xtol_rad", c.xtol_rad, Gt(0.0), "NLopt's tolerance on ψ");
  r.Integer("max_evaluations", c.max_evaluations, Between(1, 100000), "NLopt's evaluation limit per smooth piece");
  r.Finish();
  return c;
}

nlohmann::ordered_json GuidanceToJson(const GuidanceConfig& c) {
  return {{"zeta_over_eta", c.zeta_over_eta},
          {"eta", c.eta},
          {"psi0", c.psi0 == GuidanceConfig::Psi0::kCurrentYaw ? "current_yaw" : "onset_yaw"},
          {"urgency", c.urgency == GuidanceConfig::Urgency::kNone ? "none" : "inverse_ttc"},
          {"solver", c.solver == GuidanceConfig::Solver::kNlopt ? "nlopt" : "exact"},
          {"xtol_rad", c.xtol_rad},
          {"max_evaluations", c.max_evaluations}};
}

// With v_Q = r (cos ψ, sin ψ): Ṙ_i = b_i − r cos(ψ − σ_i) (Eq. 22), R_i σ̇_i = a_i − r sin(ψ − σ_i) (Eq. 23).
double GuidanceProblem::Value(double r, double psi) const {
  double j = 0.0;
  for (int i = 0; i < n; ++i) {
    const double d = psi - sigma[i];
    j += w_sigma[i] * std::abs(a[i] - r * std::sin(d)) / range[i] + w_range[i] * (b[i] - r * std::cos(d));
  }
  return j;
}

double GuidanceProblem::DerivativePsi(double r, double psi) const {
  double g = 0.0;
  for (int i = 0; i < n; ++i) {
    const double d = psi - sigma[i];
    const double s = a[i] - r * std::sin(d);
    g += w_sigma[i] * (s >= 0.0 ? -1.0 : 1.0) * r * std::cos(d) / range[i] + w_range[i] * r * std::sin(d);
  }
  return g;
}

struct GuidanceAvoider::NloptState {
  nlopt_opt opt = nullptr;
  const GuidanceProblem* problem = nullptr;
  double r = 0.0;
  double sign[GuidanceProblem::kMaxThreats];  // sign of each σ̇ term on the current piece
  int evaluations = 0;
  ~NloptState() {
    if (opt) nlopt_destroy(opt);
  }
};

namespace {

// J on the current piece, where every |·| has a fixed sign: a smooth sinusoid (and J's exact
// value there). Giving NLopt this extension, not J with its kinks at the piece's bounds, keeps
// value and gradient consistent up to the bounds.
double NloptObjective(unsigned, const double* x, double* grad, void* data) {
  auto* s = static_cast<GuidanceAvoider::NloptState*>(data);
  const GuidanceProblem& p = *s->problem;
  ++s->evaluations;
  double j = 0.0, g = 0.0;
  for (int i = 0; i < p.n; ++i) {
    const double d = x[0] - p.sigma[i], sd = std::sin(d), cd = std::cos(d);
    j += p.w_sigma[i] * s->sign[i] * (p.a[i] - s->r * sd) / p.range[i] + p.w_range[i] * (p.b[i] - s->r * cd);
    g += -p.w_sigma[i] * s->sign[i] * s->r * cd / p.range[i] + p.w_range[i] * s->r * sd;
  }
  if (grad) grad[0] = g;
  return j;
}

// J at r on a piece where every |·| keeps the sign it has at `mid` (written to `sign_out`): the
// sinusoid c + α cos ψ + β sin ψ, with cos σ_i and sin σ_i given.
struct Sinusoid {
  double c, alpha, beta;
  double scale;  // Σ of the terms' magnitudes: what rounding in J is relative to
};
Sinusoid PieceSinusoid(const GuidanceProblem& p, const double* cos_sigma, const double* sin_sigma, double r, double mid,
                       double* sign_out) {
  Sinusoid s{0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < p.n; ++i) {
    const double sign = sign_out[i] = p.a[i] - r * std::sin(mid - p.sigma[i]) >= 0.0 ? 1.0 : -1.0;
    // ± ζ (a − r sin(ψ − σ)) / R + η (b − r cos(ψ − σ)), expanded in cos ψ and sin ψ.
    const double ks = -sign * p.w_sigma[i] * r / p.range[i], kc = -p.w_range[i] * r;
    const double cs = cos_sigma[i], sn = sin_sigma[i];
    // sin(ψ − σ) = sin ψ cos σ − cos ψ sin σ; cos(ψ − σ) = cos ψ cos σ + sin ψ sin σ.
    s.alpha += ks * -sn + kc * cs;
    s.beta += ks * cs + kc * sn;
    const double c = sign * p.w_sigma[i] * p.a[i] / p.range[i] + p.w_range[i] * p.b[i];
    s.c += c;
    s.scale += std::abs(c) + std::abs(ks) + std::abs(kc);
  }
  return s;
}

// The sinusoid's maximiser nearest `mid`: the representative of atan2(β, α) within π of it.
// A piece is shorter than π, so no other representative can lie inside it.
double SinusoidPeak(const Sinusoid& s, double mid) { return mid + engine::WrapAngle(std::atan2(s.beta, s.alpha) - mid); }

}  // namespace

GuidanceAvoider::GuidanceAvoider(const GuidanceConfig& c) : c_(c), nlopt_(std::make_unique<NloptState>()) {
  nlopt_->opt = nlopt_create(NLOPT_LD_SLSQP, 1);
  nlopt_set_max_objective(nlopt_->opt, NloptObjective, nlopt_.get());
  nlopt_set_xtol_abs1(nlopt_->opt, c.xtol_rad);
  nlopt_set_maxeval(nlopt_->opt, c.max_evaluations);
}

GuidanceAvoider::~GuidanceAvoider() = default;

void GuidanceAvoider::BuildProblem(const AvoiderInput& in, GuidanceProblem& p) const {
  p.n = static_cast<int>(std::min<std::size_t>(in.threats.size(), GuidanceProblem::kMaxThreats));
  for (int i = 0; i < p.n; ++i) {
    const engine::Threat& t = in.threats[static_cast<std::size_t>(i)];
    const double s = t.engagement.los_rad, cs = std::cos(s), sn = std::sin(s);
    p.sigma[i] = s;
    p.a[i] = -t.velocity_mps.x() * sn + t.velocity_mps.y() * cs;
    p.b[i] = t.velocity_mps.x() * cs + t.velocity_mps.y() * sn;
    p.range[i] = std::max(t.engagement.range_m, 1e-3);
    double urgency = 1.0;
    if (c_.urgency == GuidanceConfig::Urgency::kInverseTtc) {
      // τ / TTC, clamped to [1, 10]: a threat colliding sooner weighs more.
      const double tau = 4.0;
      urgency = tau / std::clamp(t.engagement.ttc_s, 0.1 * tau, tau);
    }
    p.w_range[i] = c_.eta * urgency;
    p.w_sigma[i] = c_.eta * c_.zeta_over_eta * urgency;
  }
}

GuidanceAvoider::Solution GuidanceAvoider::Solve(const GuidanceProblem& p, double r_max, double psi0) {
  Solution best;
  best.r = 0.0;
  best.psi = psi0;
  best.value = p.Value(0.0, psi0);  // r = 0: independent of ψ
  int evaluations = 1;

  // Piece boundaries at r = r_max: the box ends and the kinks where a_i = r_max sin(ψ − σ_i).
  double cuts[2 * GuidanceProblem::kMaxThreats + 2];
  int n_cuts = 0;
  const double lo = psi0 - kPi / 2, hi = psi0 + kPi / 2;
  cuts[n_cuts++] = lo;
  cuts[n_cuts++] = hi;
  for (int i = 0; i < p.n; ++i) {
    if (std::abs(p.a[i]) > r_max) continue;  // |σ̇| never vanishes: no kink
    const double base = std::asin(p.a[i] / r_max);
    for (double k : {p.sigma[i] + base, p.sigma[i] + kPi - base}) {
      const double psi = psi0 + engine::WrapAngle(k - psi0);
      if (psi > lo && psi < hi) cuts[n_cuts++] = psi;
    }
  }
  std::sort(cuts, cuts + n_cuts);

  const auto consider = [&](double psi) {
    const double v = p.Value(r_max, psi);
    ++evaluations;
    if (v > best.value) best.value = v, best.r = r_max, best.psi = psi;
  };
  for (int k = 0; k < n_cuts; ++k) consider(cuts[k]);

  double cos_sigma[GuidanceProblem::kMaxThreats], sin_sigma[GuidanceProblem::kMaxThreats];
  for (int i = 0; i < p.n; ++i) cos_sigma[i] = std::cos(p.sigma[i]), sin_sigma[i] = std::sin(p.sigma[i]);

  SolveStatus status = SolveStatus::kOk;
  nlopt_->problem = &p;
  nlopt_->r = r_max;
  for (int k = 0; k + 1 < n_cuts; ++k) {
    const double a = cuts[k], b = cuts[k + 1];
    if (b - a < 1e-12) continue;
    double x = 0.5 * (a + b), f = 0.0;
    const Sinusoid piece = PieceSinusoid(p, cos_sigma, sin_sigma, r_max, x, nlopt_->sign);
    const double peak = SinusoidPeak(piece, x);
    if (c_.solver == GuidanceConfig::Solver::kExact) {
      consider(peak > a && peak < b ? peak : x);
      continue;
    }
    // A piece that cannot hold the answer is not searched. Where the sinusoid peaks outside
    // the piece (by more than NLopt's tolerance), J is highest at one of its ends, which were
    // scored with the cuts. Where even the peak, with a margin far above rounding, falls short
    // of the best so far, nothing in the piece can beat that. Searched anyway, such a piece
    // returns its end or a point a few ulps inside it, whose J beats the end's by rounding at
    // most: skipping it moves the answer by no more than that.
    const double reach = c_.xtol_rad;
    const bool peak_outside = peak < a - reach || peak > b + reach;
    const double bound = piece.c + std::hypot(piece.alpha, piece.beta) + 1e-9 * piece.scale;
    if (peak_outside || bound < best.value) continue;
    nlopt_set_lower_bound(nlopt_->opt, 0, a);
    nlopt_set_upper_bound(nlopt_->opt, 0, b);
    nlopt_->evaluations = 0;
    const nlopt_result res = nlopt_optimize(nlopt_->opt, &x, &f);
    evaluations += nlopt_->evaluations;
    if (res == NLOPT_MAXEVAL_REACHED) {
      status = std::max(status, SolveStatus::kStopped);
    } else if (res < 0 && res != NLOPT_ROUNDOFF_LIMITED) {
      status = SolveStatus::kFallback;  // counted; the candidates gathered so far stand
    }
    // Whatever NLopt returned is a feasible point, scored on the true J: it can only help.
    if (std::isfinite(x)) consider(std::clamp(x, a, b));
  }
  best.status = status;
  best.evaluations = evaluations;
  return best;
}

AvoiderOutput GuidanceAvoider::Command(const AvoiderInput& in) {
  if (in.threats.empty()) {
    // Nothing to avoid: Eq. 26 is identically zero. Follow the pilot, within r_max.
    AvoiderOutput out;
    out.velocity_mps = engine::ClipSpeed(in.pilot_velocity_mps, in.r_max_mps);
    return out;
  }
  GuidanceProblem p;
  BuildProblem(in, p);
  const double psi0 = c_.psi0 == GuidanceConfig::Psi0::kCurrentYaw ? in.uav_yaw_rad : in.yaw_at_onset_rad;
  const Solution s = Solve(p, in.r_max_mps, psi0);
  AvoiderOutput out;
  out.velocity_mps = s.r * Eigen::Vector2d(std::cos(s.psi), std::sin(s.psi));
  out.status = s.status;
  out.evaluations = s.evaluations;
  return out;
}

}  // namespace saa::avoiders
