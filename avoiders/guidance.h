#pragma once

#include <memory>

#include "avoiders/avoider.h"
#include "engine/settings.h"

namespace saa::avoiders {

/// Settings of the paper's guidance law (Eq. 26–27).
struct GuidanceConfig {
  /// ζ/η: weight of |σ̇| against Ṙ. The paper gives neither; calibrated against its published
  /// timeline (README, "Reproducing the paper").
  double zeta_over_eta = 6.25;
  double eta = 1.0;
  enum class Psi0 { kCurrentYaw, kOnsetYaw } psi0 = Psi0::kCurrentYaw;  ///< centre of the ψ box
  enum class Urgency { kNone, kInverseTtc } urgency = Urgency::kNone;   ///< per-threat weight factor
  enum class Solver { kNlopt, kExact } solver = Solver::kNlopt;
  double xtol_rad = 1e-9;   ///< NLopt's absolute tolerance on ψ
  int max_evaluations = 60; ///< per piece

  bool operator==(const GuidanceConfig&) const = default;
};

GuidanceConfig GuidanceFromJson(engine::settings::SettingsReader r);
nlohmann::ordered_json GuidanceToJson(const GuidanceConfig& c);

/// The weighted guidance objective J(r, ψ) = Σ ζ_i |σ̇_i| + Σ η_i Ṙ_i of Eq. 26 for the UAV
/// flying v_Q = r (cos ψ, sin ψ) (Eq. 27) among `threats`, with per-threat weights.
struct GuidanceProblem {
  static constexpr int kMaxThreats = 64;
  int n = 0;
  double sigma[kMaxThreats];  // line-of-sight angle σ_i
  double a[kMaxThreats];      // v_p · n_i: the object's part of R σ̇
  double b[kMaxThreats];      // v_p · e_i: the object's part of Ṙ
  double range[kMaxThreats];  // R_i
  double w_sigma[kMaxThreats], w_range[kMaxThreats];  // ζ_i, η_i

  double Value(double r, double psi) const;
  /// dJ/dψ at (r, ψ), away from kinks.
  double DerivativePsi(double r, double psi) const;
};

/// The maximiser of Eq. 26 over 0 ≤ r ≤ r_max, ψ0 − π/2 ≤ ψ ≤ ψ0 + π/2.
///
/// For fixed ψ, J is convex in r (a sum of |affine| and affine terms), so its maximum over
/// [0, r_max] lies at r = 0 or r = r_max. At r = r_max, J(ψ) is a single sinusoid between the
/// kinks where some σ̇_i = 0, and a sinusoid on an interval no longer than π has at most one
/// interior maximum. So the global maximum is the best of: r = 0; the kinks and box ends; and
/// the local maximum of each piece, which a bounded local solver (NLopt SLSQP) reaches from any
/// start in the piece. NLopt is asked only on a piece that can hold the answer: one where J's
/// sinusoid peaks inside and that peak could beat the best point so far. solver = kExact takes
/// each piece's maximum in closed form instead.
class GuidanceAvoider final : public Avoider {
 public:
  explicit GuidanceAvoider(const GuidanceConfig& c);
  ~GuidanceAvoider() override;
  std::string_view name() const override { return "guidance"; }
  AvoiderOutput Command(const AvoiderInput& in) override;

  /// Solves `p` on the box; returns (r, ψ) and the objective. Public for tests and benchmarks.
  struct Solution {
    double r = 0.0, psi = 0.0, value = 0.0;
    engine::SolveStatus status = engine::SolveStatus::kOk;
    int evaluations = 0;
  };
  Solution Solve(const GuidanceProblem& p, double r_max, double psi0);
  /// Fills `p` from the avoider input (weights per the config).
  void BuildProblem(const AvoiderInput& in, GuidanceProblem& p) const;
  struct NloptState;  ///< the reused NLopt object and its callback's data

 private:
  GuidanceConfig c_;
  std::unique_ptr<NloptState> nlopt_;
};

}  // namespace saa::avoiders
