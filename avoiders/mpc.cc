#include "avoiders/mpc.h"

#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <numbers>
#include <sstream>

namespace saa::avoiders {

using engine::SolveStatus;
using engine::settings::Between;
using engine::settings::Ge;
using engine::settings::Gt;

namespace {
constexpr double kInfinity = 2e19;  // beyond Ipopt's nlp_{lower,upper}_bound_inf (±1e19)
}

MpcConfig MpcFromJson(engine::settings::SettingsReader r) {
  MpcConfig c;
  r.Integer("horizon_steps", c.horizon_steps, Between(1, 200), "N: steps in the horizon");
  r.Number("step_s", c.step_s, Gt(0.0), "h: length of one step (horizon N h)");
  r.Number("response_time_s", c.response_time_s, Gt(0.0), "τ_v of the predicted velocity response v̇ = (u − v)/τ_v");
  r.Number("max_accel_mps2", c.max_accel_mps2, Ge(0.0), "‖v_{k+1} − v_k‖ ≤ a_max h (the tilt limit g tan 25°); 0 disables");
  r.Number("margin_m", c.margin_m, Ge(0.0), "required separation from threat i: γ4 + λ_i + margin");
  r.Number("smoothness_weight", c.smoothness_weight, Ge(0.0), "w_s on ‖u_k − u_{k−1}‖², against 1 on ‖u_k − v_pilot‖²");
  r.Integer("max_iterations", c.max_iterations, Between(1, 10000), "Ipopt's max_iter: the effort bound per solve");
  r.Number("tolerance", c.tolerance, Gt(0.0), "Ipopt's tol");
  r.Bool("warm_start", c.warm_start,
         "start from the previous primal-dual solution shifted by the time elapsed (after a fallback: the command applied); "
         "false: the pilot's");
  r.Number("replan_period_s", c.replan_period_s, Ge(0.0),
           "replan at most this often, holding the plan shifted by the time elapsed in between while it stays feasible; 0: every call");
  r.Integer("terminal_steps", c.terminal_steps, Between(0, 200),
            "E: steps past the horizon over which the last command, held, must keep every separation (cover replan_period_s)");
  r.Number("hold_tolerance_m", c.hold_tolerance_m, Ge(0.0),
           "a plan is held between replans while its predicted violation stays within this (m, m/s)");
  r.Enum("hessian", c.hessian, {{"exact", MpcConfig::Hessian::kExact}, {"limited_memory", MpcConfig::Hessian::kLimitedMemory}},
         "\"exact\" Hessian or \"limited_memory\" (Ipopt's L-BFGS)");
  r.Integer("fallback_headings", c.fallback_headings, Between(1, 3600),
            "fallback candidates: hover, and r_max at this many headings");
  r.Finish();
  return c;
}

nlohmann::ordered_json MpcToJson(const MpcConfig& c) {
  return {{"horizon_steps", c.horizon_steps},
          {"step_s", c.step_s},
          {"response_time_s", c.response_time_s},
          {"max_accel_mps2", c.max_accel_mps2},
          {"margin_m", c.margin_m},
          {"smoothness_weight", c.smoothness_weight},
          {"max_iterations", c.max_iterations},
          {"tolerance", c.tolerance},
          {"warm_start", c.warm_start},
          {"replan_period_s", c.replan_period_s},
          {"terminal_steps", c.terminal_steps},
          {"hold_tolerance_m", c.hold_tolerance_m},
          {"hessian", c.hessian == MpcConfig::Hessian::kExact ? "exact" : "limited_memory"},
          {"fallback_headings", c.fallback_headings}};
}

// ---------------------------------------------------------------------------------------------
// The model.

MpcModel::MpcModel(const MpcConfig& c)
    : n_(c.horizon_steps),
      e_(c.terminal_steps),
      h_(c.step_s),
      alpha_(-std::expm1(-c.step_s / c.response_time_s)),
      accel_bound_sq_(0.0),
      tau_alpha_(c.response_time_s * alpha_),
      w_s_(c.smoothness_weight),
      margin_(c.margin_m),
      accel_(c.max_accel_mps2 > 0.0) {
  if (accel_) accel_bound_sq_ = std::pow(c.max_accel_mps2 * h_ / alpha_, 2);
  p_ = Rows::Zero(n_ + e_ + 1, 2);
  v_ = Rows::Zero(n_ + e_ + 1, 2);
  held_.assign(static_cast<std::size_t>(2 * n_), 0.0);
  // The objective's Hessian per axis, halved: 1 + w_s (2, or 1 for the last command) on the
  // diagonal, −w_s beside it.
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n_, n_);
  for (int k = 0; k < n_; ++k) {
    a(k, k) = 1.0 + w_s_ * (k + 1 < n_ ? 2.0 : 1.0);
    if (k > 0) a(k, k - 1) = a(k - 1, k) = -w_s_;
  }
  objective_llt_.compute(a);
  rhs_ = Rows::Zero(n_, 2);
  // The prediction's coefficients: v_k = (1 − α)^k v_0 + Σ_{j<k} α (1 − α)^{k−1−j} u_j, and
  // p_{k+1} = p_k + (h − τα) u_k + τα v_k. So c_{k+1} = c_k + τα (1 − α)^k, and the u weights
  // add h − τα for u_k and τα α Σ_{j<k} (1 − α)^{k−1−j} for the earlier ones. Past N the same
  // command is held, so the sum of its weights grows by the same recursion.
  reach_v0_.assign(static_cast<std::size_t>(n_ + e_ + 1), 0.0);
  reach_u_.assign(static_cast<std::size_t>(n_ + e_ + 1), 0.0);
  double decay = 1.0, v_from_u = 0.0;  // (1 − α)^k, Σ_{j<k} α (1 − α)^{k−1−j}
  for (int k = 0; k < n_ + e_; ++k) {
    const auto i = static_cast<std::size_t>(k);
    reach_v0_[i + 1] = reach_v0_[i] + tau_alpha_ * decay;
    reach_u_[i + 1] = reach_u_[i] + (h_ - tau_alpha_) + tau_alpha_ * v_from_u;
    v_from_u = (1.0 - alpha_) * v_from_u + alpha_;
    decay *= 1.0 - alpha_;
  }
}

void MpcModel::Set(const AvoiderInput& in, const Eigen::Vector2d& applied_command) {
  p0_ = in.uav_position_m;
  v0_ = in.uav_velocity_mps;
  // The nearest threats (by distance to their periphery), nearest first.
  std::array<std::pair<double, int>, kMaxThreats> best;
  threats_ = 0;
  for (std::size_t i = 0; i < in.threats.size(); ++i) {
    const engine::Threat& t = in.threats[i];
    const double gap = (t.position_m - in.uav_position_m).norm() - t.radius_m;
    if (threats_ == kMaxThreats && gap >= best[kMaxThreats - 1].first) continue;
    int j = std::min(threats_, kMaxThreats - 1);
    for (; j > 0 && best[static_cast<std::size_t>(j - 1)].first > gap; --j)
      best[static_cast<std::size_t>(j)] = best[static_cast<std::size_t>(j - 1)];
    best[static_cast<std::size_t>(j)] = {gap, static_cast<int>(i)};
    threats_ = std::min(threats_ + 1, kMaxThreats);
  }
  for (int i = 0; i < threats_; ++i) {
    const engine::Threat& t = in.threats[static_cast<std::size_t>(best[static_cast<std::size_t>(i)].second)];
    q_[static_cast<std::size_t>(i)] = t.position_m;
    w_[static_cast<std::size_t>(i)] = t.velocity_mps;
    rho_[static_cast<std::size_t>(i)] = in.uav_radius_m + t.radius_m + margin_;
    ids_[static_cast<std::size_t>(i)] = t.track_id;
  }
  pilot_ = in.pilot_velocity_mps;
  applied_ = applied_command;
  r_max_ = in.r_max_mps;
}

int MpcModel::jacobian_nonzeros() const {
  // Dynamics: 2 rows × (3 + 4 entries) per step, less the fixed state at k = 0 (2 × 3).
  return 14 * n_ - 6 + 2 * threats_ * n_ + 2 * n_ + (accel_ ? 4 * n_ - 2 : 0) + 6 * threats_ * e_;
}

int MpcModel::hessian_nonzeros() const {
  // u diagonal and sub-diagonal, p diagonal, v diagonal, the v_k–u_k coupling of ‖u_k − v_k‖²,
  // and the terminal steps' coupling of p_N, v_N and u_{N−1}.
  return 2 * n_ + 2 * (n_ - 1) + 2 * n_ + 2 * n_ + 2 * (n_ - 1) + (e_ > 0 ? 6 : 0);
}

void MpcModel::Simulate(const double* u, Rows& p, Rows& v, int steps) const {
  p.row(0) = p0_.transpose();
  v.row(0) = v0_.transpose();
  for (int k = 0; k < steps; ++k) {
    const int j = std::min(k, n_ - 1);
    const Eigen::RowVector2d uk(u[2 * j], u[2 * j + 1]);
    p.row(k + 1) = p.row(k) + h_ * uk + tau_alpha_ * (v.row(k) - uk);
    v.row(k + 1) = v.row(k) + alpha_ * (uk - v.row(k));
  }
}

void MpcModel::CompleteStates(double* x) const {
  Simulate(x, p_, v_, n_);
  for (int k = 1; k <= n_; ++k) {
    for (int d = 0; d < 2; ++d) x[P(k, d)] = p_(k, d), x[V(k, d)] = v_(k, d);
  }
}

void MpcModel::Bounds(double* x_l, double* x_u, double* g_l, double* g_u) const {
  for (int j = 0; j < 2 * n_; ++j) x_l[j] = -r_max_, x_u[j] = r_max_;
  for (int j = 2 * n_; j < 6 * n_; ++j) x_l[j] = -kInfinity, x_u[j] = kInfinity;
  int r = 0;
  for (int k = 0; k < n_; ++k) {  // dynamics: the fixed initial state moves to the right-hand side
    for (int d = 0; d < 2; ++d) {
      g_l[r] = g_u[r] = k == 0 ? (1.0 - alpha_) * v0_[d] : 0.0;
      ++r;
      g_l[r] = g_u[r] = k == 0 ? p0_[d] + tau_alpha_ * v0_[d] : 0.0;
      ++r;
    }
  }
  for (int i = 0; i < threats_; ++i) {
    const double rho = rho_[static_cast<std::size_t>(i)];
    for (int k = 1; k <= n_; ++k, ++r) g_l[r] = rho * rho, g_u[r] = kInfinity;
  }
  for (int k = 0; k < n_; ++k, ++r) g_l[r] = -kInfinity, g_u[r] = r_max_ * r_max_;
  if (accel_) {
    for (int k = 0; k < n_; ++k, ++r) g_l[r] = -kInfinity, g_u[r] = accel_bound_sq_;
  }
  for (int i = 0; i < threats_; ++i) {
    const double rho = rho_[static_cast<std::size_t>(i)];
    for (int e = 1; e <= e_; ++e, ++r) g_l[r] = rho * rho, g_u[r] = kInfinity;
  }
}

double MpcModel::Objective(const double* x) const {
  double j = 0.0;
  for (int k = 0; k < n_; ++k) {
    const Eigen::Vector2d u(x[U(k, 0)], x[U(k, 1)]);
    const Eigen::Vector2d before = k == 0 ? applied_ : Eigen::Vector2d(x[U(k - 1, 0)], x[U(k - 1, 1)]);
    j += (u - pilot_).squaredNorm() + w_s_ * (u - before).squaredNorm();
  }
  return j;
}

void MpcModel::Gradient(const double* x, double* grad) const {
  std::fill_n(grad, 6 * n_, 0.0);
  for (int k = 0; k < n_; ++k) {
    for (int d = 0; d < 2; ++d) {
      const double u = x[U(k, d)];
      const double before = k == 0 ? applied_[d] : x[U(k - 1, d)];
      double g = 2.0 * (u - pilot_[d]) + 2.0 * w_s_ * (u - before);
      if (k + 1 < n_) g -= 2.0 * w_s_ * (x[U(k + 1, d)] - u);
      grad[U(k, d)] = g;
    }
  }
}

void MpcModel::Constraints(const double* x, double* g) const {
  int r = 0;
  for (int k = 0; k < n_; ++k) {
    for (int d = 0; d < 2; ++d) {
      const double u = x[U(k, d)];
      const double vk = k == 0 ? 0.0 : x[V(k, d)], pk = k == 0 ? 0.0 : x[P(k, d)];  // k = 0: in the bounds
      g[r++] = x[V(k + 1, d)] - (1.0 - alpha_) * vk - alpha_ * u;
      g[r++] = x[P(k + 1, d)] - pk - (h_ - tau_alpha_) * u - tau_alpha_ * vk;
    }
  }
  for (int i = 0; i < threats_; ++i) {
    for (int k = 1; k <= n_; ++k) g[r++] = (Eigen::Vector2d(x[P(k, 0)], x[P(k, 1)]) - Obstacle(i, k)).squaredNorm();
  }
  for (int k = 0; k < n_; ++k) g[r++] = x[U(k, 0)] * x[U(k, 0)] + x[U(k, 1)] * x[U(k, 1)];
  if (accel_) {
    for (int k = 0; k < n_; ++k) {
      const Eigen::Vector2d v = k == 0 ? v0_ : Eigen::Vector2d(x[V(k, 0)], x[V(k, 1)]);
      g[r++] = (Eigen::Vector2d(x[U(k, 0)], x[U(k, 1)]) - v).squaredNorm();
    }
  }
  for (int i = 0; i < threats_; ++i) {
    for (int e = 1; e <= e_; ++e) g[r++] = TerminalOffset(x, i, e).squaredNorm();
  }
}

Eigen::Vector2d MpcModel::TerminalOffset(const double* x, int i, int e) const {
  const Eigen::Vector2d p(x[P(n_, 0)], x[P(n_, 1)]), v(x[V(n_, 0)], x[V(n_, 1)]), u(x[U(n_ - 1, 0)], x[U(n_ - 1, 1)]);
  return p + TailV(e) * v + TailU(e) * u - Obstacle(i, n_ + e);
}

void MpcModel::JacobianStructure(int* rows, int* cols) const {
  int e = 0, r = 0;
  auto add = [&](int row, int col) { rows[e] = row, cols[e] = col, ++e; };
  for (int k = 0; k < n_; ++k) {
    for (int d = 0; d < 2; ++d) {
      add(r, V(k + 1, d)), add(r, U(k, d));
      if (k > 0) add(r, V(k, d));
      ++r;
      add(r, P(k + 1, d)), add(r, U(k, d));
      if (k > 0) add(r, P(k, d)), add(r, V(k, d));
      ++r;
    }
  }
  for (int i = 0; i < threats_; ++i) {
    for (int k = 1; k <= n_; ++k, ++r) add(r, P(k, 0)), add(r, P(k, 1));
  }
  for (int k = 0; k < n_; ++k, ++r) add(r, U(k, 0)), add(r, U(k, 1));
  if (accel_) {
    for (int k = 0; k < n_; ++k, ++r) {
      add(r, U(k, 0)), add(r, U(k, 1));
      if (k > 0) add(r, V(k, 0)), add(r, V(k, 1));
    }
  }
  for (int i = 0; i < threats_; ++i) {
    for (int s = 1; s <= e_; ++s, ++r) {
      add(r, P(n_, 0)), add(r, P(n_, 1)), add(r, V(n_, 0)), add(r, V(n_, 1)), add(r, U(n_ - 1, 0)), add(r, U(n_ - 1, 1));
    }
  }
}

void MpcModel::JacobianValues(const double* x, double* values) const {
  int e = 0;
  for (int k = 0; k < n_; ++k) {
    for (int d = 0; d < 2; ++d) {
      values[e++] = 1.0, values[e++] = -alpha_;
      if (k > 0) values[e++] = -(1.0 - alpha_);
      values[e++] = 1.0, values[e++] = -(h_ - tau_alpha_);
      if (k > 0) values[e++] = -1.0, values[e++] = -tau_alpha_;
    }
  }
  for (int i = 0; i < threats_; ++i) {
    for (int k = 1; k <= n_; ++k) {
      const Eigen::Vector2d d2 = 2.0 * (Eigen::Vector2d(x[P(k, 0)], x[P(k, 1)]) - Obstacle(i, k));
      values[e++] = d2.x(), values[e++] = d2.y();
    }
  }
  for (int k = 0; k < n_; ++k) values[e++] = 2.0 * x[U(k, 0)], values[e++] = 2.0 * x[U(k, 1)];
  if (accel_) {
    for (int k = 0; k < n_; ++k) {
      const Eigen::Vector2d v = k == 0 ? v0_ : Eigen::Vector2d(x[V(k, 0)], x[V(k, 1)]);
      const Eigen::Vector2d e2 = 2.0 * (Eigen::Vector2d(x[U(k, 0)], x[U(k, 1)]) - v);
      values[e++] = e2.x(), values[e++] = e2.y();
      if (k > 0) values[e++] = -e2.x(), values[e++] = -e2.y();
    }
  }
  for (int i = 0; i < threats_; ++i) {
    for (int s = 1; s <= e_; ++s) {
      const Eigen::Vector2d d2 = 2.0 * TerminalOffset(x, i, s);
      const double c = TailV(s), d = TailU(s);
      values[e++] = d2.x(), values[e++] = d2.y(), values[e++] = c * d2.x(), values[e++] = c * d2.y();
      values[e++] = d * d2.x(), values[e++] = d * d2.y();
    }
  }
}

void MpcModel::HessianStructure(int* rows, int* cols) const {
  int e = 0;
  auto add = [&](int row, int col) { rows[e] = row, cols[e] = col, ++e; };  // lower triangle: row ≥ col
  for (int k = 0; k < n_; ++k) {
    for (int d = 0; d < 2; ++d) {
      add(U(k, d), U(k, d));
      if (k > 0) add(U(k, d), U(k - 1, d));
    }
  }
  for (int k = 1; k <= n_; ++k) add(P(k, 0), P(k, 0)), add(P(k, 1), P(k, 1));
  for (int k = 1; k <= n_; ++k) {
    for (int d = 0; d < 2; ++d) {
      add(V(k, d), V(k, d));
      if (k < n_) add(V(k, d), U(k, d));
    }
  }
  if (e_ > 0) {
    for (int d = 0; d < 2; ++d) add(P(n_, d), U(n_ - 1, d)), add(V(n_, d), U(n_ - 1, d)), add(V(n_, d), P(n_, d));
  }
}

void MpcModel::HessianValues(double obj_factor, const double* lambda, double* values) const {
  // Multipliers by block: dynamics (linear, no curvature), separation, speed, acceleration.
  const double* sep = lambda + 4 * n_;
  const double* speed = sep + threats_ * n_;
  const double* accel = speed + n_;
  const double* terminal = accel + (accel_ ? n_ : 0);
  // The terminal steps' curvature, 2 λ AᵀA per axis with A = (1, c_e, e h − c_e) on (p_N, v_N, u_{N−1}).
  double pp = 0.0, vv = 0.0, uu = 0.0, vp = 0.0, up = 0.0, vu = 0.0;
  for (int i = 0; i < threats_; ++i) {
    for (int s = 1; s <= e_; ++s) {
      const double l = 2.0 * terminal[i * e_ + (s - 1)];
      const double c = TailV(s), d = TailU(s);
      pp += l, vv += l * c * c, uu += l * d * d, vp += l * c, up += l * d, vu += l * c * d;
    }
  }
  int e = 0;
  for (int k = 0; k < n_; ++k) {
    const double diag = obj_factor * 2.0 * (1.0 + w_s_ * (k + 1 < n_ ? 2.0 : 1.0)) + 2.0 * speed[k] +
                        (accel_ ? 2.0 * accel[k] : 0.0) + (k + 1 == n_ ? uu : 0.0);
    for (int d = 0; d < 2; ++d) {
      values[e++] = diag;
      if (k > 0) values[e++] = -2.0 * obj_factor * w_s_;
    }
  }
  for (int k = 1; k <= n_; ++k) {
    double w = 0.0;
    for (int i = 0; i < threats_; ++i) w += sep[i * n_ + (k - 1)];
    const double diag = 2.0 * w + (k == n_ ? pp : 0.0);
    values[e++] = diag, values[e++] = diag;
  }
  for (int k = 1; k <= n_; ++k) {
    const double nu = accel_ && k < n_ ? accel[k] : 0.0;
    for (int d = 0; d < 2; ++d) {
      values[e++] = 2.0 * nu + (k == n_ ? vv : 0.0);
      if (k < n_) values[e++] = -2.0 * nu;
    }
  }
  if (e_ > 0) {
    for (int d = 0; d < 2; ++d) values[e++] = up, values[e++] = vu, values[e++] = vp;
  }
}

double MpcModel::MaxViolation(const double* u, int steps) const {
  const int last = steps < 0 ? n_ + e_ : std::clamp(steps, 1, n_ + e_);
  Simulate(u, p_, v_, last);
  double worst = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < threats_; ++i) {
    for (int k = 1; k <= last; ++k) {
      worst = std::max(worst, rho_[static_cast<std::size_t>(i)] - (p_.row(k).transpose() - Obstacle(i, k)).norm());
    }
  }
  const double accel_bound = std::sqrt(accel_bound_sq_);
  for (int k = 0; k < std::min(last, n_); ++k) {
    const Eigen::Vector2d uk(u[2 * k], u[2 * k + 1]);
    worst = std::max(worst, uk.norm() - r_max_);
    if (accel_) worst = std::max(worst, (uk - v_.row(k).transpose()).norm() - accel_bound);
  }
  return worst;
}

MpcModel::Rows MpcModel::Positions(const double* u) const {
  Simulate(u, p_, v_, n_ + e_);
  return p_.bottomRows(n_ + e_);
}

double MpcModel::HeldClearance(const Eigen::Vector2d& u) const {
  for (int k = 0; k < n_; ++k) held_[static_cast<std::size_t>(2 * k)] = u.x(), held_[static_cast<std::size_t>(2 * k + 1)] = u.y();
  Simulate(held_.data(), p_, v_, n_ + e_);
  double worst = std::numeric_limits<double>::infinity();
  for (int k = 1; k <= n_ + e_; ++k) {
    for (int i = 0; i < threats_; ++i) {
      worst = std::min(worst, (p_.row(k).transpose() - Obstacle(i, k)).norm() - rho_[static_cast<std::size_t>(i)]);
    }
  }
  return worst;
}

void MpcModel::UnconstrainedCommands(double* u) const {
  rhs_.rowwise() = pilot_.transpose();
  rhs_.row(0) += w_s_ * applied_.transpose();
  objective_llt_.solveInPlace(rhs_);
  for (int k = 0; k < n_; ++k) u[2 * k] = rhs_(k, 0), u[2 * k + 1] = rhs_(k, 1);
}

bool MpcModel::CertainlyInfeasible(double tolerance) const {
  // An accepted plan keeps ‖u_k‖ ≤ r_max + tolerance. Rounding: the bound is computed in another
  // order than Simulate's recursion; 1e-9 m covers it.
  const double speed = r_max_ + tolerance;
  for (int k = 1; k <= n_ + e_; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const Eigen::Vector2d centre = p0_ + reach_v0_[kk] * v0_;
    const double reach = speed * reach_u_[kk];
    for (int i = 0; i < threats_; ++i) {
      if ((centre - Obstacle(i, k)).norm() + reach < rho_[static_cast<std::size_t>(i)] - tolerance - 1e-9) return true;
    }
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// Ipopt.

namespace {

std::mutex& IpoptMutex() {  // MUMPS is not thread-safe (coin-or/Ipopt#733)
  static std::mutex m;
  return m;
}

/// Ipopt and MUMPS allocate their factorisation workspace afresh for every solve and free it
/// after. glibc hands freed memory at the top of the heap back to the kernel beyond 128 KiB
/// (and serves blocks above its mmap threshold by mmap), so every solve paid for page faults on
/// memory it had just returned: 73 000 of them over 10 default encounters, a fifth of the run.
/// Keeping up to 512 MiB of freed memory, and serving blocks below 32 MiB from the heap, removes
/// them (1 000 faults; the peak resident set is unchanged, 17 MB) without changing any result.
/// The setting is the process's, made once, by the first mpc avoider built.
void KeepFreedMemoryForIpopt() {
#if defined(__GLIBC__)
  static std::once_flag once;
  std::call_once(once, [] {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 512 << 20);
  });
#endif
}

constexpr std::array<std::pair<Ipopt::ApplicationReturnStatus, std::string_view>, 19> kStatusNames = {{
    {Ipopt::Solve_Succeeded, "Solve_Succeeded"},
    {Ipopt::Solved_To_Acceptable_Level, "Solved_To_Acceptable_Level"},
    {Ipopt::Infeasible_Problem_Detected, "Infeasible_Problem_Detected"},
    {Ipopt::Search_Direction_Becomes_Too_Small, "Search_Direction_Becomes_Too_Small"},
    {Ipopt::Diverging_Iterates, "Diverging_Iterates"},
    {Ipopt::User_Requested_Stop, "User_Requested_Stop"},
    {Ipopt::Feasible_Point_Found, "Feasible_Point_Found"},
    {Ipopt::Maximum_Iterations_Exceeded, "Maximum_Iterations_Exceeded"},
    {Ipopt::Restoration_Failed, "Restoration_Failed"},
    {Ipopt::Error_In_Step_Computation, "Error_In_Step_Computation"},
    {Ipopt::Maximum_CpuTime_Exceeded, "Maximum_CpuTime_Exceeded"},
    {Ipopt::Not_Enough_Degrees_Of_Freedom, "Not_Enough_Degrees_Of_Freedom"},
    {Ipopt::Invalid_Problem_Definition, "Invalid_Problem_Definition"},
    {Ipopt::Invalid_Option, "Invalid_Option"},
    {Ipopt::Invalid_Number_Detected, "Invalid_Number_Detected"},
    {Ipopt::Unrecoverable_Exception, "Unrecoverable_Exception"},
    {Ipopt::NonIpopt_Exception_Thrown, "NonIpopt_Exception_Thrown"},
    {Ipopt::Insufficient_Memory, "Insufficient_Memory"},
    {Ipopt::Internal_Error, "Internal_Error"},
}};

// A primal-dual point: x, bound multipliers z_L and z_U, constraint multipliers λ.
struct Iterate {
  std::vector<double> x, z_l, z_u, lambda;
  void Resize(std::size_t n, std::size_t m) { x.resize(n), z_l.resize(n), z_u.resize(n), lambda.resize(m); }
};

// The TNLP over MpcModel: Ipopt's view of one horizon problem.
class MpcTnlp final : public Ipopt::TNLP {
 public:
  MpcTnlp(const MpcModel& model, const Iterate& start, Iterate& solution) : model_(model), start_(start), solution_(solution) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = model_.variables();
    m = model_.constraints();
    nnz_jac_g = model_.jacobian_nonzeros();
    nnz_h_lag = model_.hessian_nonzeros();
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index, Ipopt::Number* g_l,
                       Ipopt::Number* g_u) override {
    model_.Bounds(x_l, x_u, g_l, g_u);
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* z_l, Ipopt::Number* z_u,
                          Ipopt::Index m, bool init_lambda, Ipopt::Number* lambda) override {
    if (init_x) std::copy_n(start_.x.data(), n, x);
    if (init_z) std::copy_n(start_.z_l.data(), n, z_l), std::copy_n(start_.z_u.data(), n, z_u);
    if (init_lambda) std::copy_n(start_.lambda.data(), m, lambda);
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& f) override {
    f = model_.Objective(x);
    return true;
  }
  bool eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* g) override {
    model_.Gradient(x, g);
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    model_.Constraints(x, g);
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols,
                  Ipopt::Number* values) override {
    if (values == nullptr)
      model_.JacobianStructure(rows, cols);
    else
      model_.JacobianValues(x, values);
    return true;
  }
  bool eval_h(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Number obj_factor, Ipopt::Index, const Ipopt::Number* lambda, bool,
              Ipopt::Index, Ipopt::Index* rows, Ipopt::Index* cols, Ipopt::Number* values) override {
    if (values == nullptr)
      model_.HessianStructure(rows, cols);
    else
      model_.HessianValues(obj_factor, lambda, values);
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number* z_l,
                         const Ipopt::Number* z_u, Ipopt::Index m, const Ipopt::Number*, const Ipopt::Number* lambda,
                         Ipopt::Number, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    solution_.Resize(static_cast<std::size_t>(n), static_cast<std::size_t>(m));
    std::copy_n(x, n, solution_.x.data());
    std::copy_n(z_l, n, solution_.z_l.data());
    std::copy_n(z_u, n, solution_.z_u.data());
    std::copy_n(lambda, m, solution_.lambda.data());
    finalized_ = true;
  }
  bool finalized() const { return finalized_; }
  void Begin() { finalized_ = false; }

 private:
  const MpcModel& model_;
  const Iterate& start_;
  Iterate& solution_;
  bool finalized_ = false;
};

// v at fractional step t of a per-step family: old[base + k · width + r], k = 0 … steps − 1,
// linearly interpolated, the last step held.
double Interpolated(const std::vector<double>& old, int base, int width, int r, int steps, double t) {
  t = std::min(t, static_cast<double>(steps - 1));
  const int k0 = static_cast<int>(std::floor(t)), k1 = std::min(k0 + 1, steps - 1);
  const double f = t - k0;
  return (1.0 - f) * old[static_cast<std::size_t>(base + k0 * width + r)] +
         f * old[static_cast<std::size_t>(base + k1 * width + r)];
}

// Shifts every per-step family of `old` by `shift` steps into `out` (same layout).
void ShiftFamily(const std::vector<double>& old, std::vector<double>& out, int base, int width, int steps, double shift) {
  for (int k = 0; k < steps; ++k) {
    for (int r = 0; r < width; ++r)
      out[static_cast<std::size_t>(base + k * width + r)] = Interpolated(old, base, width, r, steps, k + shift);
  }
}

}  // namespace

constexpr double kFeasibilityTol = 1e-3;  // m, m/s: what we accept from Ipopt (held plans: hold_tolerance_m)

struct MpcAvoider::Impl {
  MpcConfig c;
  MpcModel model;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Iterate start, solution, plan;                                  // plan: the last accepted solution, for warm starts
  Ipopt::SmartPtr<MpcTnlp> tnlp;                                  // one object, so that Ipopt can re-optimise it
  int structure = -1;                                             // threats in the problem Ipopt last built; −1: none
  double plan_time_s = std::numeric_limits<double>::quiet_NaN();  // NaN: no plan to warm-start from
  std::array<int, MpcModel::kMaxThreats> plan_ids{};              // the plan's threats, in constraint order
  int plan_threats = 0;
  std::vector<double> held;                                       // the plan shifted, 2N commands
  Eigen::Vector2d applied = Eigen::Vector2d::Zero();
  bool applied_valid = false;  // false: nothing commanded yet this encounter
  std::array<engine::SolverStatusCount, kStatusNames.size() + 4> statuses{};
  int iterations = 0;
  std::string_view status = "none";

  explicit Impl(const MpcConfig& config) : c(config), model(config) {
    const std::size_t n = static_cast<std::size_t>(model.variables());
    const std::size_t m = static_cast<std::size_t>(4 * c.horizon_steps + (MpcModel::kMaxThreats + 2) * c.horizon_steps +
                                                   MpcModel::kMaxThreats * c.terminal_steps);
    for (Iterate* it : {&start, &solution, &plan}) {
      it->x.reserve(n), it->z_l.reserve(n), it->z_u.reserve(n), it->lambda.reserve(m);
      it->Resize(n, 0);
    }
    held.resize(2 * static_cast<std::size_t>(c.horizon_steps));
    tnlp = new MpcTnlp(model, start, solution);
    for (std::size_t i = 0; i < kStatusNames.size(); ++i) statuses[i].status = kStatusNames[i].second;
    statuses[kStatusNames.size()].status = "no_threats";
    statuses[kStatusNames.size() + 1].status = "unconstrained";
    statuses[kStatusNames.size() + 2].status = "certainly_infeasible";
    statuses.back().status = "held_plan";
    KeepFreedMemoryForIpopt();
    const std::lock_guard<std::mutex> lock(IpoptMutex());
    app = IpoptApplicationFactory();
    Ipopt::OptionsList& o = *app->Options();
    o.SetIntegerValue("print_level", 0);
    o.SetStringValue("sb", "yes");  // no banner
    o.SetIntegerValue("max_iter", c.max_iterations);
    o.SetNumericValue("tol", c.tolerance);
    o.SetStringValue("hessian_approximation", c.hessian == MpcConfig::Hessian::kExact ? "exact" : "limited-memory");
    // A monotone barrier keeps a warm start's small μ (the adaptive strategy restarts from a
    // large one). The starting point and multipliers are ours, so Ipopt need not move them.
    o.SetStringValue("mu_strategy", "monotone");
    for (const char* name : {"warm_start_bound_push", "warm_start_bound_frac", "warm_start_slack_bound_push",
                             "warm_start_slack_bound_frac", "warm_start_mult_bound_push"}) {
      o.SetNumericValue(name, 1e-6);
    }
    // MUMPS's scalings cost more than they give on these small, well-scaled systems.
    o.SetIntegerValue("mumps_permuting_scaling", 0);
    o.SetIntegerValue("mumps_scaling", 0);
    // Iterative refinement only when the residual asks for it (Ipopt still refines up to
    // max_refinement_steps then): each refinement is a MUMPS back-solve (its cost:
    // docs/performance.md, "Measurements behind the code").
    o.SetIntegerValue("min_refinement_steps", 0);
    std::istringstream no_options_file;  // Initialize() would read ./ipopt.opt: results must not depend on the cwd
    if (app->Initialize(no_options_file) != Ipopt::Solve_Succeeded) throw std::runtime_error("mpc: Ipopt failed to initialise");
  }

  void Count(std::string_view name) {
    for (auto& st : statuses) {
      if (st.status == name) ++st.count;
    }
  }

  /// Fills `start` for the current model: the plan shifted by the time elapsed, else the
  /// command now applied held, clipped to r_max; without warm starts, or before any command this
  /// encounter, the pilot's. After a fallback the command applied is the fallback's, which keeps
  /// the separations if any candidate does, where the pilot's would start Ipopt deep inside
  /// them. Returns true if the plan's multipliers carried over too (same threats in the same
  /// order).
  bool Start(const AvoiderInput& in) {
    const int n = c.horizon_steps, t = model.threats();
    start.Resize(static_cast<std::size_t>(model.variables()), static_cast<std::size_t>(model.constraints()));
    const bool have_plan =
        c.warm_start && std::isfinite(plan_time_s) && in.t_s >= plan_time_s && in.t_s - plan_time_s < n * c.step_s;
    if (!have_plan) {
      const Eigen::Vector2d u = engine::ClipSpeed(c.warm_start && applied_valid ? applied : in.pilot_velocity_mps, in.r_max_mps);
      for (int k = 0; k < n; ++k)
        start.x[static_cast<std::size_t>(2 * k)] = u.x(), start.x[static_cast<std::size_t>(2 * k + 1)] = u.y();
      model.CompleteStates(start.x.data());
      return false;
    }
    const double shift = (in.t_s - plan_time_s) / c.step_s;
    ShiftFamily(plan.x, start.x, 0, 2, n, shift);
    model.CompleteStates(start.x.data());  // states consistent with the shifted commands
    if (!SameThreatsAsPlan()) return false;
    std::fill(start.z_l.begin(), start.z_l.end(), 0.0);
    std::fill(start.z_u.begin(), start.z_u.end(), 0.0);
    ShiftFamily(plan.z_l, start.z_l, 0, 2, n, shift);  // only u has bounds
    ShiftFamily(plan.z_u, start.z_u, 0, 2, n, shift);
    ShiftFamily(plan.lambda, start.lambda, 0, 4, n, shift);                                          // dynamics
    for (int i = 0; i < t; ++i) ShiftFamily(plan.lambda, start.lambda, 4 * n + i * n, 1, n, shift);  // separation
    ShiftFamily(plan.lambda, start.lambda, 4 * n + t * n, 1, n, shift);                              // speed
    const int terminal = model.constraints() - t * model.terminal_steps();                           // first terminal row
    if (terminal > 4 * n + t * n + n) ShiftFamily(plan.lambda, start.lambda, 4 * n + t * n + n, 1, n, shift);  // acceleration
    std::copy(plan.lambda.begin() + terminal, plan.lambda.begin() + model.constraints(), start.lambda.begin() + terminal);
    return true;
  }

  /// The model holds the plan's threats, in the plan's constraint order.
  bool SameThreatsAsPlan() const {
    if (model.threats() != plan_threats) return false;
    for (int i = 0; i < plan_threats; ++i) {
      if (plan_ids[static_cast<std::size_t>(i)] != model.threat_id(i)) return false;
    }
    return true;
  }

  /// Between replans: the plan held and shifted, i.e. its command for the step the time
  /// elapsed falls in (each held for one step h, as the prediction assumes), if the same threats
  /// are in view and the rest of the plan, from that step on with its last command held, still
  /// keeps every constraint predicted from the current state to within hold_tolerance_m.
  bool HoldPlan(const AvoiderInput& in, AvoiderOutput& out) {
    if (!(c.replan_period_s > 0.0) || !std::isfinite(plan_time_s)) return false;
    const double age = in.t_s - plan_time_s;
    if (!(age >= 0.0 && age < c.replan_period_s - 1e-9)) return false;
    if (!SameThreatsAsPlan()) return false;
    const int n = c.horizon_steps;
    const int shift = static_cast<int>(std::floor(age / c.step_s + 1e-9));
    if (shift >= n) return false;
    for (int k = 0; k < n; ++k) {
      const std::size_t from = static_cast<std::size_t>(2 * std::min(k + shift, n - 1));
      held[static_cast<std::size_t>(2 * k)] = plan.x[from], held[static_cast<std::size_t>(2 * k + 1)] = plan.x[from + 1];
    }
    // Steps 1 … N from now, and past them as far as the plan looked ahead: step k of the held
    // plan ends at now + k h, and the plan kept its constraints to plan_time + (N + E) h.
    const int covered = std::max(n, n + c.terminal_steps - static_cast<int>(std::ceil(age / c.step_s - 1e-9)));
    if (model.MaxViolation(held.data(), covered) > c.hold_tolerance_m) return false;
    out.velocity_mps = {held[0], held[1]};
    out.status = SolveStatus::kOk;
    out.solved = false;
    status = "held_plan";
    Count(status);
    return true;
  }

  /// The objective's own minimiser, if it keeps every constraint (see
  /// MpcModel::UnconstrainedCommands): then it is the optimum, exactly, and Ipopt is not asked.
  /// Every constraint is inactive there, so the plan's multipliers are zero.
  bool Unconstrained(const AvoiderInput& in, AvoiderOutput& out) {
    solution.Resize(static_cast<std::size_t>(model.variables()), static_cast<std::size_t>(model.constraints()));
    model.UnconstrainedCommands(solution.x.data());
    if (!(model.MaxViolation(solution.x.data()) <= 0.0)) return false;
    model.CompleteStates(solution.x.data());
    std::fill(solution.z_l.begin(), solution.z_l.end(), 0.0);
    std::fill(solution.z_u.begin(), solution.z_u.end(), 0.0);
    std::fill(solution.lambda.begin(), solution.lambda.end(), 0.0);
    out.velocity_mps = {solution.x[0], solution.x[1]};
    out.status = SolveStatus::kOk;
    status = "unconstrained";
    Count(status);
    Keep(in.t_s);
    return true;
  }

  /// Ipopt from the warm start; its plan if it is feasible, else the fallback.
  void Solve(const AvoiderInput& in, AvoiderOutput& out) {
    const bool dual_warm_start = Start(in);

    Ipopt::ApplicationReturnStatus result = Ipopt::Internal_Error;
    bool finalized = false;
    {
      const std::lock_guard<std::mutex> lock(IpoptMutex());
      try {
        Ipopt::OptionsList& o = *app->Options();
        // With the previous multipliers the iterate is already near-central for a small μ.
        o.SetStringValue("warm_start_init_point", dual_warm_start ? "yes" : "no");
        o.SetNumericValue("mu_init", dual_warm_start ? 1e-4 : 0.1);
        // Same sparsity as the last solve (same threat count): re-optimise, which keeps Ipopt's
        // algorithm objects. Reset() forces a fresh build, so that a result never depends on an
        // earlier encounter.
        const Ipopt::SmartPtr<Ipopt::TNLP> problem(Ipopt::GetRawPtr(tnlp));
        tnlp->Begin();
        result = structure == model.threats() ? app->ReOptimizeTNLP(problem) : app->OptimizeTNLP(problem);
        structure = model.threats();
        finalized = tnlp->finalized();
        if (Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics(); Ipopt::IsValid(stats)) {
          iterations = stats->IterationCount();
        }
      } catch (...) {
        result = Ipopt::NonIpopt_Exception_Thrown;
      }
    }
    status = "Internal_Error";
    for (const auto& [code, name] : kStatusNames) {
      if (code == result) status = name;
    }
    Count(status);
    out.evaluations = iterations;

    const bool feasible = finalized && model.MaxViolation(solution.x.data()) <= kFeasibilityTol;
    const bool success =
        result == Ipopt::Solve_Succeeded || result == Ipopt::Solved_To_Acceptable_Level || result == Ipopt::Feasible_Point_Found;
    const bool stopped = result == Ipopt::Maximum_Iterations_Exceeded || result == Ipopt::Maximum_CpuTime_Exceeded ||
                         result == Ipopt::Search_Direction_Becomes_Too_Small || result == Ipopt::User_Requested_Stop;
    if (feasible && (success || stopped)) {
      out.status = success ? SolveStatus::kOk : SolveStatus::kStopped;
      out.velocity_mps = {solution.x[0], solution.x[1]};
      Keep(in.t_s);
    } else {
      Fallback(in, out);
    }
  }

  /// The best command held over the horizon (see the class comment).
  void Fallback(const AvoiderInput& in, AvoiderOutput& out) {
    out.status = SolveStatus::kFallback;
    const Eigen::Vector2d pilot = in.pilot_velocity_mps;
    double best_clear = -std::numeric_limits<double>::infinity(), best_dev = std::numeric_limits<double>::infinity();
    Eigen::Vector2d best = Eigen::Vector2d::Zero();
    for (int h = -1; h < c.fallback_headings; ++h) {
      const double psi = 2.0 * std::numbers::pi * h / c.fallback_headings;
      const Eigen::Vector2d u =
          h < 0 ? Eigen::Vector2d::Zero() : Eigen::Vector2d(in.r_max_mps * std::cos(psi), in.r_max_mps * std::sin(psi));
      const double clear = std::min(model.HeldClearance(u), 0.0);  // all safe candidates tie on 0
      const double dev = (u - pilot).squaredNorm();
      if (clear > best_clear || (clear == best_clear && dev < best_dev)) best_clear = clear, best_dev = dev, best = u;
    }
    out.velocity_mps = best;
    plan_time_s = std::numeric_limits<double>::quiet_NaN();  // nothing to warm-start from
  }

  void Keep(double t_s) {
    plan.x = solution.x, plan.z_l = solution.z_l, plan.z_u = solution.z_u, plan.lambda = solution.lambda;
    plan_time_s = t_s;
    plan_threats = model.threats();
    for (int i = 0; i < plan_threats; ++i) plan_ids[static_cast<std::size_t>(i)] = model.threat_id(i);
  }
};

MpcAvoider::MpcAvoider(const MpcConfig& c) : impl_(std::make_unique<Impl>(c)) {}
MpcAvoider::~MpcAvoider() {
  const std::lock_guard<std::mutex> lock(IpoptMutex());
  impl_->tnlp = nullptr;
  impl_->app = nullptr;
}

void MpcAvoider::Reset() {
  impl_->plan_time_s = std::numeric_limits<double>::quiet_NaN();
  impl_->plan_threats = 0;
  impl_->applied.setZero();
  impl_->applied_valid = false;
  for (auto& st : impl_->statuses) st.count = 0;
  impl_->iterations = 0;
  impl_->status = "none";
  impl_->structure = -1;
}

std::span<const engine::SolverStatusCount> MpcAvoider::solver_statuses() const { return impl_->statuses; }
int MpcAvoider::last_iterations() const { return impl_->iterations; }
std::string_view MpcAvoider::last_status() const { return impl_->status; }
const std::vector<double>& MpcAvoider::last_plan() const { return impl_->solution.x; }
const std::vector<double>& MpcAvoider::last_start() const { return impl_->start.x; }
const MpcModel& MpcAvoider::model() const { return impl_->model; }

AvoiderOutput MpcAvoider::Command(const AvoiderInput& in) {
  Impl& s = *impl_;
  AvoiderOutput out;
  s.model.Set(in, s.applied_valid ? s.applied : in.uav_velocity_mps);
  s.iterations = 0;
  if (s.model.threats() == 0) {  // nothing to avoid
    out.velocity_mps = engine::ClipSpeed(in.pilot_velocity_mps, in.r_max_mps);
    s.status = "no_threats";
    s.Count(s.status);
    return out;
  }
  if (!s.HoldPlan(in, out) && !s.Unconstrained(in, out)) {
    if (s.model.CertainlyInfeasible(kFeasibilityTol)) {  // Ipopt's answer would be refused
      s.status = "certainly_infeasible";
      s.Count(s.status);
      s.Fallback(in, out);
    } else {
      s.Solve(in, out);
    }
  }
  // A plan keeps ‖u‖ ≤ r_max only to Ipopt's tolerance (kFeasibilityTol): the command keeps it
  // exactly, as the contract asks.
  out.velocity_mps = engine::ClipSpeed(out.velocity_mps, in.r_max_mps);
  s.applied = out.velocity_mps;
  s.applied_valid = true;
  return out;
}

}  // namespace saa::avoiders
