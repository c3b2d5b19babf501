#pragma once

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "avoiders/avoider.h"
#include "engine/settings.h"

namespace saa::avoiders {

/// Settings of the model-predictive avoider (docs/model.md, "Avoiders"; the defaults and their reasons in docs/avoiders.md).
struct MpcConfig {
  int horizon_steps = 20;          ///< N
  double step_s = 0.1;             ///< h: the horizon spans N h
  /// τ_v of the closed-loop horizontal velocity response v̇ = (u − v) / τ_v. The velocity loop's
  /// gain k_v = 5 /s gives 0.2 s (the measured step response settles to 2 % in 0.69 s ≈ 3.5 τ_v).
  double response_time_s = 0.2;
  /// Bound on the predicted acceleration ‖v_{k+1} − v_k‖ / h, the controller's tilt limit
  /// g tan 25° ≈ 4.57 m/s² rounded down; 0 disables the constraint.
  double max_accel_mps2 = 4.5;
  double margin_m = 0.5;           ///< required separation: γ4 + λ_i + margin
  double smoothness_weight = 1.0;  ///< w_s on ‖u_k − u_{k−1}‖² against 1 on ‖u_k − v_pilot‖²
  /// Ipopt max_iter: the effort bound (Ipopt 3.11's max_cpu_time accumulates across solves, so
  /// it cannot bound one). Warm-started solves take 2–3; on the default campaign, 15 instead of
  /// 40 halves the mean solve time at no cost in collisions (README, "Baselines").
  int max_iterations = 15;
  double tolerance = 1e-6;         ///< Ipopt tol
  /// Start from the previous plan shifted by the time elapsed, or without one (after a
  /// fallback) from the command applied; false: from the pilot's command every time.
  bool warm_start = true;
  /// Replan at most this often. In between, the plan is held and shifted (the command of the
  /// step the time elapsed falls in, each held for h as the prediction assumes) while the same
  /// threats are in view and the shifted plan still keeps every constraint predicted from the
  /// current state, to within hold_tolerance_m; otherwise it replans at once. 0: solve at every
  /// evaluation.
  double replan_period_s = 0.3;
  /// How far the held plan's prediction may break a constraint before a replan (m for
  /// separation, m/s for speed and acceleration). A plan resting on a separation breaks it at
  /// the next evaluation by the track's noise and the model's error; 30 mm is 6 % of the
  /// default margin, and the plan is replaced within replan_period_s regardless (how far failed
  /// holds broke their plans: docs/performance.md, "Measurements behind the code").
  double hold_tolerance_m = 0.03;
  /// Steps past the horizon over which the last command, held, must keep every separation
  /// too. A plan is held for up to replan_period_s, and the hold is checked over the N steps
  /// from the current time, so the plan should cover N h + replan_period_s: without this, a plan
  /// whose last step touches a separation fails the check at the next evaluation and forces a
  /// replan. 0: the horizon alone.
  int terminal_steps = 3;
  enum class Hessian { kExact, kLimitedMemory } hessian = Hessian::kExact;
  int fallback_headings = 32;      ///< fallback candidates: r_max at this many headings, plus hover

  bool operator==(const MpcConfig&) const = default;
};

MpcConfig MpcFromJson(engine::settings::SettingsReader r);
nlohmann::ordered_json MpcToJson(const MpcConfig& c);

/// The horizon problem, independent of Ipopt (so that tests check its derivatives directly).
///
/// Prediction, exact for the first-order response v̇ = (u − v) / τ_v with the command u_k held
/// for h (α = 1 − e^{−h/τ_v}):
///   v_{k+1} = v_k + α (u_k − v_k),   p_{k+1} = p_k + h u_k + τ_v α (v_k − u_k).
/// Objective:
///   J = Σ_k ‖u_k − v_pilot‖² + w_s Σ_k ‖u_k − u_{k−1}‖²     (u_{−1}: the command now applied).
/// Constraints, all smooth:
///   ‖p_k − q_i − w_i k h‖² ≥ (γ4 + λ_i + margin)²   every threat i, k = 1 … N + E (constant velocity),
///   ‖u_k‖² ≤ r_max²,   ‖u_k − v_k‖² ≤ (a_max h / α)²  (i.e. ‖v_{k+1} − v_k‖ ≤ a_max h).
/// The E terminal steps N + 1 … N + E hold the last command u_{N−1}: there
/// p_{N+e} = p_N + c_e v_N + (e h − c_e) u_{N−1}, c_e = τ α Σ_{j<e} (1 − α)^j, and no more
/// variables are needed. (Their acceleration is bounded by the last step's.)
///
/// The problem is posed in multiple-shooting form: the variables are
/// x = (u_0 … u_{N−1}, p_1 … p_N, v_1 … v_N) ∈ R^{6N} and the prediction enters as 4N linear
/// equality constraints. Every other constraint then touches one or two steps, so the KKT matrix
/// is banded and its size grows linearly in N and in the threats. (The condensed form, u only,
/// has a dense KKT matrix; docs/performance.md, "Measurements behind the code", compares them.)
/// First and second derivatives are exact.
class MpcModel {
 public:
  static constexpr int kMaxThreats = 16;  ///< the nearest threats beyond this many are dropped
  using Rows = Eigen::Matrix<double, Eigen::Dynamic, 2>;

  explicit MpcModel(const MpcConfig& c);

  /// Loads the UAV state, the pilot's command, the threats (nearest first, at most
  /// kMaxThreats) and the command now applied.
  void Set(const AvoiderInput& in, const Eigen::Vector2d& applied_command);

  int steps() const { return n_; }
  int variables() const { return 6 * n_; }
  int threats() const { return threats_; }
  int threat_id(int i) const { return ids_[static_cast<std::size_t>(i)]; }  ///< track id of threat slot i
  int terminal_steps() const { return e_; }
  int constraints() const { return 4 * n_ + threats_ * n_ + n_ + (accel_ ? n_ : 0) + threats_ * e_; }
  int jacobian_nonzeros() const;
  int hessian_nonzeros() const;
  double r_max() const { return r_max_; }
  const Eigen::Vector2d& pilot() const { return pilot_; }

  void Bounds(double* x_l, double* x_u, double* g_l, double* g_u) const;
  double Objective(const double* x) const;
  void Gradient(const double* x, double* grad) const;
  void Constraints(const double* x, double* g) const;
  void JacobianStructure(int* rows, int* cols) const;
  void JacobianValues(const double* x, double* values) const;
  void HessianStructure(int* rows, int* cols) const;
  void HessianValues(double obj_factor, const double* lambda, double* values) const;

  /// Fills x's states (p, v) from its commands u by the prediction: a consistent point.
  void CompleteStates(double* x) const;
  /// Largest violation at the commands u (the first 2N entries of a point), the states
  /// predicted from them: in metres for separation, m/s for speed and for ‖u_k − v_k‖; ≤ 0 when
  /// feasible. Only steps 1 … `steps` count (separation at p_1 … p_steps, speed and
  /// acceleration of the commands before them); −1: all N + E.
  double MaxViolation(const double* u, int steps = -1) const;
  /// Predicted positions p_1 … p_{N+E} (row k − 1) for the commands u, u_{N−1} held past N.
  Rows Positions(const double* u) const;
  /// Smallest predicted clearance ‖p_k − q_ik‖ − ρ_i over threats and steps 1 … N + E when the
  /// command `u` is held throughout (+inf without threats).
  double HeldClearance(const Eigen::Vector2d& u) const;
  /// The minimiser of the objective alone, every constraint ignored, into `u` (2N commands):
  /// per axis the N × N system (I + w_s D) u = v_pilot 1 + w_s u_{−1} e_0, with D the
  /// second-difference matrix of the smoothness term, factorised once. If it keeps every
  /// constraint it is the problem's global optimum: J is strictly convex, and no feasible point
  /// can do better than its unconstrained minimum.
  void UnconstrainedCommands(double* u) const;
  /// True if every command sequence this avoider would accept from a solver, i.e. one with
  /// ‖u_k‖ ≤ r_max to within `tolerance`, breaks some separation by more than `tolerance`
  /// metres. The test is a sufficient one: p_k = p_0 + c_k v_0 + Σ_j a_kj u_j with every
  /// a_kj > 0, so p_k lies in the disc about p_0 + c_k v_0 of radius (r_max + tolerance) Σ_j a_kj,
  /// and it asks whether that disc lies inside a threat's required separation at some step. That
  /// happens once the UAV is well inside a margin, within the first steps' reach.
  bool CertainlyInfeasible(double tolerance) const;

 private:
  int U(int k, int d) const { return 2 * k + d; }                   // k = 0 … N − 1
  int P(int k, int d) const { return 2 * n_ + 2 * (k - 1) + d; }    // k = 1 … N
  int V(int k, int d) const { return 4 * n_ + 2 * (k - 1) + d; }    // k = 1 … N
  // Rows 0 … steps (at most N + E), u_{N−1} held past N.
  void Simulate(const double* u, Rows& p, Rows& v, int steps) const;
  Eigen::Vector2d TerminalOffset(const double* x, int i, int e) const;  // p_{N+e} − q_i at N + e, from x
  // The terminal steps' weights on v_N and u_{N−1}: c_e is the prediction's v_0 weight after e steps.
  double TailV(int e) const { return reach_v0_[static_cast<std::size_t>(e)]; }
  double TailU(int e) const { return e * h_ - TailV(e); }
  Eigen::Vector2d Obstacle(int i, int k) const { return q_[static_cast<std::size_t>(i)] + (k * h_) * w_[static_cast<std::size_t>(i)]; }

  int n_, e_;
  double h_, alpha_, accel_bound_sq_, tau_alpha_, w_s_, margin_;
  bool accel_;
  Eigen::Vector2d p0_ = Eigen::Vector2d::Zero(), v0_ = Eigen::Vector2d::Zero();
  std::array<Eigen::Vector2d, kMaxThreats> q_{}, w_{};  // threat i at step k: q + w k h
  std::array<double, kMaxThreats> rho_{};               // required separation
  std::array<int, kMaxThreats> ids_{};                  // track ids
  int threats_ = 0;
  Eigen::Vector2d pilot_ = Eigen::Vector2d::Zero(), applied_ = Eigen::Vector2d::Zero();
  double r_max_ = 1.5;
  mutable Rows p_, v_;  // scratch for Simulate
  mutable std::vector<double> held_;  // scratch: a held command, 2N
  std::vector<double> reach_v0_, reach_u_;     // c_k and Σ_j a_kj, k = 0 … N + E (CertainlyInfeasible)
  Eigen::LLT<Eigen::MatrixXd> objective_llt_;  // I + w_s D, for UnconstrainedCommands
  mutable Rows rhs_;                           // scratch: its right-hand sides, N × 2
};

/// A model-predictive avoider solved with Ipopt through its TNLP interface, in the spirit of the
/// paper's reference [6] (see MpcModel for the problem). It replans at most every
/// replan_period_s and holds the shifted plan in between (see MpcConfig). Each solve is
/// warm-started from the previous plan shifted by the time elapsed (primal-dual when the threats
/// are the same), or with no plan (after a fallback) from the command applied, and bounded by
/// max_iterations.
///
/// Two exact tests come before Ipopt. If the objective's own minimiser keeps every constraint, it
/// is the optimum: its first command, status kOk, solver status "unconstrained". If no command
/// sequence can keep some separation to within 1 mm (MpcModel::CertainlyInfeasible), no plan
/// Ipopt returned would be accepted: the fallback at once, solver status "certainly_infeasible".
///
/// Outcomes: Ipopt's success (or acceptable level) → the plan's first command, status kOk.
/// Iteration limit or a stalled search with a feasible point → that point, kStopped. Anything
/// else, or a returned point that violates the constraints by more than 1 mm (infeasibility,
/// restoration failure, ...) → the fallback, kFallback: among hover and r_max at
/// fallback_headings headings, each held over the horizon and its terminal steps, the one
/// nearest the pilot's command that keeps every predicted separation; if none does, the one with
/// the largest smallest clearance. Every Ipopt return status is counted (solver_statuses()).
///
/// MUMPS, Ipopt's linear solver in Debian, is not thread-safe, so solves from different threads
/// are serialised by a process-wide mutex: a campaign's other avoiders still run in parallel.
class MpcAvoider final : public Avoider {
 public:
  explicit MpcAvoider(const MpcConfig& c);
  ~MpcAvoider() override;
  std::string_view name() const override { return "mpc"; }
  void Reset() override;
  AvoiderOutput Command(const AvoiderInput& in) override;
  std::span<const engine::SolverStatusCount> solver_statuses() const override;

  /// After Command(): Ipopt's iterations, its raw return status, the last point it returned
  /// (6N values: u, p, v as in MpcModel) and the model it solved (for tests and benchmarks).
  int last_iterations() const;
  std::string_view last_status() const;
  const std::vector<double>& last_plan() const;
  /// The point Ipopt was last started from (6N values, as last_plan()).
  const std::vector<double>& last_start() const;
  const MpcModel& model() const;
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace saa::avoiders
