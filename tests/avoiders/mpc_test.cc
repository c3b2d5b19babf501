#include "avoiders/mpc.h"

#include <cmath>
#include <map>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "engine/rng.h"
#include "engine/simulation.h"
#include "testing/flight.h"

namespace saa::avoiders {
namespace {

engine::Threat MakeThreat(Eigen::Vector2d p, Eigen::Vector2d v, double radius, int id) {
  engine::Threat t;
  t.position_m = p;
  t.velocity_mps = v;
  t.radius_m = radius;
  t.track_id = id;
  return t;
}

struct Problem {
  std::vector<engine::Threat> threats;
  AvoiderInput in;
};

// Random encounters: n threats 4–15 m away, each flying roughly at the UAV.
Problem RandomProblem(int n, std::uint64_t k) {
  const engine::CounterRng rng(77, k, engine::Stream::kGeometry);
  std::uint64_t j = 0;
  auto u = [&](double lo, double hi) { return lo + (hi - lo) * engine::UniformOpen01(rng.Words(0, j++)[0]); };
  Problem p;
  for (int i = 0; i < n; ++i) {
    const double bearing = u(-3.0, 3.0), range = u(4.0, 15.0);
    const Eigen::Vector2d pos = range * Eigen::Vector2d(std::cos(bearing), std::sin(bearing));
    const Eigen::Vector2d aim = (Eigen::Vector2d(u(-2, 2), u(-2, 2)) - pos).normalized();
    p.threats.push_back(MakeThreat(pos, u(0.0, 2.5) * aim, u(0.3, 1.5), i + 1));
  }
  p.in.uav_velocity_mps = {u(-1.2, 1.2), u(-1.2, 1.2)};
  p.in.pilot_velocity_mps = {1.2, 0.3};
  p.in.r_max_mps = 1.5;
  p.in.threats = p.threats;
  return p;
}

// The dense matrix of a triplet list.
Eigen::MatrixXd Dense(int rows, int cols, const std::vector<int>& r, const std::vector<int>& c, const std::vector<double>& v) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(rows, cols);
  for (std::size_t e = 0; e < v.size(); ++e) m(r[e], c[e]) += v[e];
  return m;
}

TEST(MpcModel, DerivativesMatchFiniteDifferences) {
  for (int threats : {1, 3}) {
    const Problem prob = RandomProblem(threats, 3);
    MpcConfig cfg;
    cfg.horizon_steps = 8;  // small enough for dense finite differences, same code paths
    MpcModel m(cfg);
    m.Set(prob.in, {0.4, -0.2});
    const int n = m.variables(), rows = m.constraints();
    const engine::CounterRng rng(9, 1, engine::Stream::kGeometry);
    std::vector<double> x(static_cast<std::size_t>(n)), lambda(static_cast<std::size_t>(rows));
    for (int i = 0; i < n; ++i) x[static_cast<std::size_t>(i)] = 4.0 * engine::UniformOpen01(rng.Words(0, static_cast<std::uint64_t>(i))[0]) - 2.0;
    for (int i = 0; i < rows; ++i) lambda[static_cast<std::size_t>(i)] = engine::UniformOpen01(rng.Words(1, static_cast<std::uint64_t>(i))[0]) - 0.3;
    const double sigma = 0.7, h = 1e-6;

    // Gradient.
    std::vector<double> grad(static_cast<std::size_t>(n));
    m.Gradient(x.data(), grad.data());
    for (int j = 0; j < n; ++j) {
      std::vector<double> a = x, b = x;
      a[static_cast<std::size_t>(j)] += h, b[static_cast<std::size_t>(j)] -= h;
      EXPECT_NEAR(grad[static_cast<std::size_t>(j)], (m.Objective(a.data()) - m.Objective(b.data())) / (2 * h), 1e-6) << j;
    }

    // Jacobian: structure valid, values against central differences of the constraints.
    const int nnz = m.jacobian_nonzeros();
    std::vector<int> jr(static_cast<std::size_t>(nnz)), jc(static_cast<std::size_t>(nnz));
    std::vector<double> jv(static_cast<std::size_t>(nnz));
    m.JacobianStructure(jr.data(), jc.data());
    m.JacobianValues(x.data(), jv.data());
    std::set<std::pair<int, int>> seen;
    for (int e = 0; e < nnz; ++e) {
      ASSERT_TRUE(jr[static_cast<std::size_t>(e)] >= 0 && jr[static_cast<std::size_t>(e)] < rows);
      ASSERT_TRUE(jc[static_cast<std::size_t>(e)] >= 0 && jc[static_cast<std::size_t>(e)] < n);
      EXPECT_TRUE(seen.insert({jr[static_cast<std::size_t>(e)], jc[static_cast<std::size_t>(e)]}).second) << "duplicate entry";
    }
    const Eigen::MatrixXd jac = Dense(rows, n, jr, jc, jv);
    auto constraints = [&](const std::vector<double>& at) {
      Eigen::VectorXd g(rows);
      m.Constraints(at.data(), g.data());
      return g;
    };
    Eigen::MatrixXd jac_fd(rows, n);
    for (int j = 0; j < n; ++j) {
      std::vector<double> a = x, b = x;
      a[static_cast<std::size_t>(j)] += h, b[static_cast<std::size_t>(j)] -= h;
      jac_fd.col(j) = (constraints(a) - constraints(b)) / (2 * h);
    }
    EXPECT_LT((jac - jac_fd).cwiseAbs().maxCoeff(), 1e-5) << threats << " threats";

    // Hessian of the Lagrangian σ f + λᵀ g: lower triangle only, against differences of its gradient.
    const int hnz = m.hessian_nonzeros();
    std::vector<int> hr(static_cast<std::size_t>(hnz)), hc(static_cast<std::size_t>(hnz));
    std::vector<double> hv(static_cast<std::size_t>(hnz));
    m.HessianStructure(hr.data(), hc.data());
    m.HessianValues(sigma, lambda.data(), hv.data());
    seen.clear();
    for (int e = 0; e < hnz; ++e) {
      EXPECT_GE(hr[static_cast<std::size_t>(e)], hc[static_cast<std::size_t>(e)]) << "upper-triangle entry";
      EXPECT_TRUE(seen.insert({hr[static_cast<std::size_t>(e)], hc[static_cast<std::size_t>(e)]}).second) << "duplicate entry";
    }
    Eigen::MatrixXd hess = Dense(n, n, hr, hc, hv);
    hess = hess + hess.transpose() - Eigen::MatrixXd(hess.diagonal().asDiagonal());
    auto lagrangian_gradient = [&](const std::vector<double>& at) {
      Eigen::VectorXd g(n);
      m.Gradient(at.data(), g.data());
      std::vector<double> v(static_cast<std::size_t>(nnz));
      m.JacobianValues(at.data(), v.data());
      const Eigen::Map<const Eigen::VectorXd> l(lambda.data(), rows);
      return Eigen::VectorXd(sigma * g + Dense(rows, n, jr, jc, v).transpose() * l);
    };
    Eigen::MatrixXd hess_fd(n, n);
    for (int j = 0; j < n; ++j) {
      std::vector<double> a = x, b = x;
      a[static_cast<std::size_t>(j)] += h, b[static_cast<std::size_t>(j)] -= h;
      hess_fd.col(j) = (lagrangian_gradient(a) - lagrangian_gradient(b)) / (2 * h);
    }
    EXPECT_LT((hess - hess_fd).cwiseAbs().maxCoeff(), 1e-5) << threats << " threats";
  }
}

TEST(MpcModel, PredictionMatchesTheClosedLoopVehicle) {
  // A 0.5 m/s step (below every saturation): the model's prediction against the full vehicle
  // (controller, mixer, rigid body) over the 2 s horizon.
  const engine::Config c = testing::OpenSky({0.0, 0.0}, {0.5, 0.2}, 2.0);
  engine::Simulation sim(c);
  MpcConfig cfg;  // τ_v = 0.2 s fits best: 0.15 / 0.18 / 0.2 / 0.25 s give 3.7 / 2.8 / 2.5 / 3.7 cm
  MpcModel m(cfg);
  AvoiderInput in;
  in.r_max_mps = 1.5;
  m.Set(in, {0, 0});
  std::vector<double> u(static_cast<std::size_t>(2 * cfg.horizon_steps));
  for (int k = 0; k < cfg.horizon_steps; ++k) u[static_cast<std::size_t>(2 * k)] = 0.5, u[static_cast<std::size_t>(2 * k + 1)] = 0.2;
  const auto predicted = m.Positions(u.data());
  const int per_step = static_cast<int>(std::lround(cfg.step_s / c.sim.dt_s));
  const Eigen::Vector2d origin(sim.state()[engine::state::kX], sim.state()[engine::state::kY]);
  double worst = 0.0;
  for (int k = 1; k <= cfg.horizon_steps; ++k) {
    for (int s = 0; s < per_step; ++s) sim.Step();
    const Eigen::Vector2d actual = Eigen::Vector2d(sim.state()[engine::state::kX], sim.state()[engine::state::kY]) - origin;
    worst = std::max(worst, (predicted.row(k - 1).transpose() - actual).norm());
  }
  std::printf("  worst predicted-position error over the horizon: %.4f m\n", worst);
  EXPECT_LT(worst, 0.03);  // metres, over 2 s and 1.1 m travelled
  // A model that ignored the lag (α = 1) would be off by about v τ_v = 0.1 m.
}

// The prediction stepped on by hand, the last command held past N: p_1 … p_{N+E}.
std::vector<Eigen::Vector2d> PredictByHand(const MpcConfig& cfg, const AvoiderInput& in, const double* u, int steps) {
  const double alpha = -std::expm1(-cfg.step_s / cfg.response_time_s), ta = cfg.response_time_s * alpha;
  Eigen::Vector2d p = in.uav_position_m, v = in.uav_velocity_mps;
  std::vector<Eigen::Vector2d> out;
  for (int k = 0; k < steps; ++k) {
    const int j = std::min(k, cfg.horizon_steps - 1);
    const Eigen::Vector2d uk(u[2 * j], u[2 * j + 1]);
    p += cfg.step_s * uk + ta * (v - uk);
    v += alpha * (uk - v);
    out.push_back(p);
  }
  return out;
}

// The largest separation broken at steps 1 … `steps` by the positions `p`, against the threats of
// `in` moving at constant velocity.
double SeparationBroken(const MpcConfig& cfg, const AvoiderInput& in, const std::vector<Eigen::Vector2d>& p, int steps) {
  double worst = -1e300;
  for (const engine::Threat& t : in.threats) {
    const double rho = in.uav_radius_m + t.radius_m + cfg.margin_m;
    for (int k = 1; k <= steps; ++k)
      worst =
          std::max(worst, rho - (p[static_cast<std::size_t>(k - 1)] - t.position_m - (k * cfg.step_s) * t.velocity_mps).norm());
  }
  return worst;
}

TEST(MpcModel, TerminalStepsContinueThePredictionWithTheLastCommandHeld) {
  // The E terminal separations are affine in (p_N, v_N, u_{N−1}): against the prediction's own
  // recursion, stepped on by hand past N with the last command held, at a random point.
  const Problem prob = RandomProblem(3, 5);
  const MpcConfig cfg;
  MpcModel m(cfg);
  m.Set(prob.in, {0.1, 0.2});
  const int n = m.steps(), e = m.terminal_steps(), t = m.threats();
  ASSERT_EQ(e, 3);
  ASSERT_EQ(t, 3);
  const engine::CounterRng rng(12, 1, engine::Stream::kGeometry);
  std::vector<double> x(static_cast<std::size_t>(m.variables()));
  for (int i = 0; i < 2 * n; ++i)
    x[static_cast<std::size_t>(i)] = 3.0 * engine::UniformOpen01(rng.Words(0, static_cast<std::uint64_t>(i))[0]) - 1.5;
  m.CompleteStates(x.data());
  const std::vector<Eigen::Vector2d> p = PredictByHand(cfg, prob.in, x.data(), n + e);
  const MpcModel::Rows rows = m.Positions(x.data());
  ASSERT_EQ(rows.rows(), n + e);
  Eigen::VectorXd g(m.constraints());
  m.Constraints(x.data(), g.data());
  const int first = m.constraints() - t * e;  // the terminal rows come last, threat by threat
  for (int k = 1; k <= n + e; ++k)
    EXPECT_LT((rows.row(k - 1).transpose() - p[static_cast<std::size_t>(k - 1)]).norm(), 1e-12) << k;
  for (int i = 0; i < t; ++i) {
    const engine::Threat& th = prob.threats[static_cast<std::size_t>(m.threat_id(i) - 1)];
    for (int s = 1; s <= e; ++s) {
      const Eigen::Vector2d q = th.position_m + ((n + s) * cfg.step_s) * th.velocity_mps;
      EXPECT_NEAR(g[first + i * e + s - 1], (p[static_cast<std::size_t>(n + s - 1)] - q).squaredNorm(), 1e-9) << i << " " << s;
    }
  }
}

TEST(MpcModel, UnconstrainedCommandsZeroTheObjectiveGradient) {
  // The objective is strictly convex in u and does not depend on p or v, so its minimiser is
  // where the u part of the gradient vanishes; from there every step raises J.
  for (const double w_s : {1.0, 0.1, 7.0}) {
    for (std::uint64_t k = 0; k < 10; ++k) {
      const Problem prob = RandomProblem(2, 500 + k);
      MpcConfig cfg;
      cfg.smoothness_weight = w_s;
      MpcModel m(cfg);
      const Eigen::Vector2d applied(0.1 * static_cast<double>(k) - 0.5, 0.7);
      m.Set(prob.in, applied);
      std::vector<double> x(static_cast<std::size_t>(m.variables())), grad(x.size());
      m.UnconstrainedCommands(x.data());
      m.Gradient(x.data(), grad.data());
      for (int j = 0; j < 2 * m.steps(); ++j)
        EXPECT_NEAR(grad[static_cast<std::size_t>(j)], 0.0, 1e-12) << "w_s " << w_s << ", u entry " << j;
      const double j0 = m.Objective(x.data());
      for (int j = 0; j < 2 * m.steps(); ++j) {
        for (const double d : {-1e-3, 1e-3}) {
          std::vector<double> y = x;
          y[static_cast<std::size_t>(j)] += d;
          EXPECT_GT(m.Objective(y.data()), j0) << j;
        }
      }
      // The commands move from the one applied towards the pilot's, monotonically.
      const auto at = [&](int s) {
        return Eigen::Vector2d(x[static_cast<std::size_t>(2 * s)], x[static_cast<std::size_t>(2 * s + 1)]);
      };
      EXPECT_LT((at(0) - applied).norm(), (prob.in.pilot_velocity_mps - applied).norm());
      for (int i = 1; i < m.steps(); ++i) {
        EXPECT_LE((at(i) - prob.in.pilot_velocity_mps).norm(), (at(i - 1) - prob.in.pilot_velocity_mps).norm() + 1e-15) << i;
      }
    }
  }
  // Applied = pilot: the pilot's command throughout, exactly the objective's zero.
  const Problem prob = RandomProblem(1, 7);
  MpcModel m{MpcConfig{}};
  m.Set(prob.in, prob.in.pilot_velocity_mps);
  std::vector<double> x(static_cast<std::size_t>(m.variables()));
  m.UnconstrainedCommands(x.data());
  EXPECT_NEAR(m.Objective(x.data()), 0.0, 1e-28);
}

TEST(MpcModel, CertainlyInfeasibleOnlyWhereEveryCommandBreaksASeparation) {
  // One object at a random bearing from a UAV, the two closing at random speeds.
  // - The disc bound is exact: with every command r_max + 1 mm held straight away from the
  //   object's step-k position, p_k is the disc's farthest point. So the test must say
  //   infeasible exactly when, at some step, even that command leaves the object within
  //   ρ − 1 mm. Checked 1e-7 m either side of the range where that changes (found by
  //   bisection), so every step's bound is tested at its edge, not only the first step's.
  // - Where it says infeasible, 300 random command sequences within r_max + 1 mm and the 32
  //   held headings at that speed all break a separation by more than 1 mm.
  // Steps N + 1 … N + E hold the last command: a horizon of 4 steps puts them in range.
  for (const int horizon : {20, 4}) {
    const engine::CounterRng rng(41, 2, engine::Stream::kGeometry);
    std::uint64_t j = 0;
    auto u01 = [&] { return engine::UniformOpen01(rng.Words(0, j++)[0]); };
    const double tol = 1e-3, rho = 1.5, extreme = 1.5 + tol;
    MpcConfig config;
    config.horizon_steps = horizon;
    MpcModel m{config};
    const int n = m.steps(), last = n + m.terminal_steps();
    std::vector<double> u(static_cast<std::size_t>(2 * n), 0.0);
    const auto hold = [&](const Eigen::Vector2d& c) {
      for (int i = 0; i < n; ++i) u[static_cast<std::size_t>(2 * i)] = c.x(), u[static_cast<std::size_t>(2 * i + 1)] = c.y();
    };
    std::map<int, int> deciding_step;
    int edges = 0;
    for (int trial = 0; trial < 60; ++trial) {
      const double bearing = 6.283 * u01();
      const Eigen::Vector2d dir(std::cos(bearing), std::sin(bearing)), across(-dir.y(), dir.x());
      const Eigen::Vector2d v0 = 3.0 * u01() * dir + (u01() - 0.5) * across, w = -2.0 * u01() * dir + (u01() - 0.5) * across;
      std::vector<engine::Threat> t(1);
      AvoiderInput in;
      in.uav_radius_m = 0.5;  // ρ = 0.5 + 0.5 + margin 0.5
      in.uav_velocity_mps = v0;
      in.pilot_velocity_mps = {1.0, 0.0};
      in.r_max_mps = 1.5;
      const auto object = [&](int k) -> Eigen::Vector2d { return t[0].position_m + (0.1 * k) * w; };
      // Sets the object at `range`; returns whether the extreme commands all fail, and at which step.
      const auto set = [&](double range, int* step = nullptr) {
        t[0] = MakeThreat(range * dir, w, 0.5, 1);
        in.threats = t;
        m.Set(in, v0);
        hold(Eigen::Vector2d::Zero());
        const MpcModel::Rows centre = m.Positions(u.data());  // p_0 + c_k v_0
        for (int k = 1; k <= last; ++k) {
          hold(extreme * (centre.row(k - 1).transpose() - object(k)).normalized());
          if ((m.Positions(u.data()).row(k - 1).transpose() - object(k)).norm() < rho - tol - 1e-9) {
            if (step != nullptr) *step = k;
            return true;
          }
        }
        return false;
      };
      double lo = 0.0, hi = 6.0;
      if (!set(lo) || set(hi)) continue;
      for (int it = 0; it < 60; ++it) (set(0.5 * (lo + hi)) ? lo : hi) = 0.5 * (lo + hi);
      int step = 0;
      ASSERT_TRUE(set(lo - 1e-7, &step));
      EXPECT_TRUE(m.CertainlyInfeasible(tol)) << "trial " << trial << ", range " << lo - 1e-7;
      ++deciding_step[step];
      ASSERT_FALSE(set(hi + 1e-7));
      EXPECT_FALSE(m.CertainlyInfeasible(tol)) << "trial " << trial << ", range " << hi + 1e-7;

      set(lo - 1e-3);
      ASSERT_TRUE(m.CertainlyInfeasible(tol));
      ++edges;
      double best = 1e300;  // the least separation broken, over every sequence tried
      for (int s = 0; s < 300 + 32; ++s) {
        for (int k = 0; k < n; ++k) {
          const double a = s < 300 ? 6.283 * u01() : 6.283 * (s - 300) / 32.0, r = s < 300 ? extreme * std::sqrt(u01()) : extreme;
          u[static_cast<std::size_t>(2 * k)] = r * std::cos(a), u[static_cast<std::size_t>(2 * k + 1)] = r * std::sin(a);
        }
        const MpcModel::Rows p = m.Positions(u.data());
        double worst = -1e300;
        for (int k = 1; k <= last; ++k) worst = std::max(worst, rho - (p.row(k - 1).transpose() - object(k)).norm());
        best = std::min(best, worst);
      }
      EXPECT_GT(best, tol) << "trial " << trial;
    }
    std::printf("  N = %d: %d edges; deciding step (count):", n, edges);
    for (const auto& [k, count] : deciding_step) std::printf(" %d (%d)", k, count);
    std::printf("\n");
    EXPECT_GT(edges, 30);
    EXPECT_GT(edges - deciding_step[1], 10);  // edges decided beyond the first step
    if (n == 4) {
      EXPECT_GT(deciding_step[5] + deciding_step[6] + deciding_step[7], 5);  // and past the horizon
    }
  }
}

TEST(Mpc, AFeasibleUnconstrainedOptimumIsTakenWithoutIpopt) {
  // A small object behind the UAV, flying away: the pilot's command keeps every constraint, so
  // the objective's own minimiser is the answer, and no Ipopt iteration is spent.
  MpcAvoider a{MpcConfig{}};
  std::vector<engine::Threat> far = {MakeThreat({-6.0, 0.0}, {-1.0, 0.0}, 0.3, 1)};
  AvoiderInput in;
  in.uav_velocity_mps = {0.8, 0.0};
  in.pilot_velocity_mps = {1.2, 0.3};
  in.r_max_mps = 1.5;
  in.threats = far;
  const AvoiderOutput out = a.Command(in);
  EXPECT_TRUE(out.solved);
  EXPECT_EQ(out.status, engine::SolveStatus::kOk);
  EXPECT_EQ(a.last_status(), "unconstrained");
  EXPECT_EQ(a.last_iterations(), 0);
  std::vector<double> u(static_cast<std::size_t>(a.model().variables()));
  a.model().UnconstrainedCommands(u.data());
  EXPECT_EQ(out.velocity_mps, Eigen::Vector2d(u[0], u[1]));
  EXPECT_LE(a.model().MaxViolation(u.data()), 0.0);
  // The plan's states follow its commands, so it can be held and shifted like a solved one.
  a.model().CompleteStates(u.data());
  EXPECT_EQ(a.last_plan(), u);

  // An object ahead, closing: the pilot's command would break the separation, so Ipopt solves.
  std::vector<engine::Threat> ahead = {MakeThreat({6.0, 1.0}, {-1.0, 0.0}, 0.5, 2)};
  in.threats = ahead;
  in.t_s = 1.0;
  a.Command(in);
  EXPECT_EQ(a.last_status(), "Solve_Succeeded");
  EXPECT_GT(a.last_iterations(), 0);
  a.model().UnconstrainedCommands(u.data());
  EXPECT_GT(a.model().MaxViolation(u.data()), 0.0);
}

TEST(Mpc, ConstraintsHoldInItsOwnPredictionWheneverIpoptSucceeds) {
  MpcAvoider a{MpcConfig{}};
  std::map<std::string, int> seen;
  int successes = 0;
  for (int n : {1, 2, 5}) {
    for (std::uint64_t k = 0; k < 30; ++k) {
      const Problem p = RandomProblem(n, 100 * static_cast<std::uint64_t>(n) + k);
      a.Reset();
      const AvoiderOutput out = a.Command(p.in);
      ++seen[std::string(a.last_status())];
      ASSERT_TRUE(out.velocity_mps.allFinite());
      EXPECT_LE(out.velocity_mps.norm(), 1.5 + 1e-6);
      if (a.last_status() == "Solve_Succeeded" || a.last_status() == "unconstrained") {
        ++successes;
        EXPECT_EQ(out.status, engine::SolveStatus::kOk);
        EXPECT_LE(a.model().MaxViolation(a.last_plan().data()), a.last_status() == "unconstrained" ? 0.0 : 1e-4)
            << n << " threats, set " << k;
        EXPECT_EQ(out.velocity_mps, Eigen::Vector2d(a.last_plan()[0], a.last_plan()[1]));
      }
      if (out.status == engine::SolveStatus::kFallback) {  // a hover or r_max candidate
        EXPECT_TRUE(out.velocity_mps.norm() < 1e-12 || std::abs(out.velocity_mps.norm() - 1.5) < 1e-9);
      }
    }
  }
  EXPECT_GT(successes, 45);  // most of these problems are feasible
  for (const auto& [status, count] : seen) std::printf("  %-32s %d\n", status.c_str(), count);
}

TEST(Mpc, InfeasibleProblemFallsBackToTheSafestHeldCommand) {
  // A large object already inside the required separation, closing fast from the north: no plan
  // keeps ρ, so Ipopt cannot succeed; the fallback flies away at r_max.
  MpcAvoider a{MpcConfig{}};
  std::vector<engine::Threat> t = {MakeThreat({2.5, 0.0}, {-1.0, 0.0}, 1.0, 1)};
  AvoiderInput in;
  in.pilot_velocity_mps = {1.0, 0.0};
  in.r_max_mps = 1.5;
  in.threats = t;
  const AvoiderOutput out = a.Command(in);
  EXPECT_EQ(out.status, engine::SolveStatus::kFallback) << a.last_status();
  EXPECT_EQ(a.last_status(), "certainly_infeasible");  // so Ipopt was not asked
  EXPECT_NEAR(out.velocity_mps.norm(), 1.5, 1e-9);
  EXPECT_LT(out.velocity_mps.x(), -1.0);  // away from the object
  // Every status is counted, and the counts add up to the calls.
  std::int64_t total = 0;
  for (const auto& s : a.solver_statuses()) total += s.count;
  EXPECT_EQ(total, 1);
}

TEST(Mpc, WarmStartReducesIterations) {
  // The paper scenario with LIDAR perception: Ipopt iterations summed over every solve.
  auto iterations = [](bool warm) {
    engine::Config c;
    c.avoider.name = "mpc";
    c.avoider.sections["mpc"] = {{"warm_start", warm}};
    const auto a = MakeAvoider("mpc", c);
    engine::Simulation sim(c, a.get());
    sim.Run();
    EXPECT_FALSE(sim.metrics().collision());
    std::int64_t counted = 0, held = 0, closed_form = 0;
    for (const auto& s : a->solver_statuses()) {
      (s.status.starts_with("held_") ? held : counted) += s.count;
      if (s.status == "no_threats" || s.status == "unconstrained" || s.status == "certainly_infeasible") closed_form += s.count;
    }
    EXPECT_EQ(counted, sim.metrics().avoidance.solves);  // every status counted
    EXPECT_EQ(held, sim.metrics().avoidance.held_commands);
    return std::pair{sim.metrics().avoidance.solver_evaluations, sim.metrics().avoidance.solves - closed_form};
  };
  // Per Ipopt call (closed-form answers spend no iteration either way). Measured: 6.1 against
  // 10.1 over 9 calls each; a warm start that did not help would give about the same.
  const auto [warm, calls_warm] = iterations(true);
  const auto [cold, calls_cold] = iterations(false);
  ASSERT_GT(calls_warm, 5);
  ASSERT_GT(calls_cold, 5);
  const double per_call_warm = static_cast<double>(warm) / static_cast<double>(calls_warm);
  const double per_call_cold = static_cast<double>(cold) / static_cast<double>(calls_cold);
  std::printf("  Ipopt iterations per call: warm %.2f over %lld calls, cold %.2f over %lld\n", per_call_warm,
              static_cast<long long>(calls_warm), per_call_cold, static_cast<long long>(calls_cold));
  EXPECT_LT(per_call_warm, 0.75 * per_call_cold);
}

TEST(Mpc, BetweenReplansThePlanIsHeldAndShifted) {
  // One threat. The first call solves; calls within the replan period, with the UAV where the
  // plan predicted it and the threat moved on at its velocity, return the plan's command for
  // the step the time elapsed falls in, without a solve; at the period it solves again.
  MpcConfig config;  // h = 0.1 s, replan period 0.3 s
  MpcAvoider a{config};
  Problem p = RandomProblem(1, 3);
  p.in.t_s = 10.0;
  const AvoiderOutput first = a.Command(p.in);
  ASSERT_TRUE(first.solved);
  ASSERT_EQ(first.status, engine::SolveStatus::kOk);
  const std::vector<double> plan = a.last_plan();  // u_0 … u_{N−1}, p_1 … p_N, v_1 … v_N
  const int n = config.horizon_steps;
  const engine::Threat threat = p.threats[0];
  for (const auto& [dt, step] : {std::pair{0.025, 0}, {0.1, 1}, {0.2, 2}, {0.275, 2}}) {
    p.in.t_s = 10.0 + dt;
    if (step > 0) {  // at the step: the predicted state; within it, the last one (a frozen world)
      const auto k = static_cast<std::size_t>(2 * (step - 1));
      p.in.uav_position_m = {plan[2 * n + k], plan[2 * n + k + 1]};
      p.in.uav_velocity_mps = {plan[4 * n + k], plan[4 * n + k + 1]};
      p.threats[0].position_m = threat.position_m + (0.1 * step) * threat.velocity_mps;
      p.in.threats = p.threats;
    }
    const AvoiderOutput held = a.Command(p.in);
    EXPECT_FALSE(held.solved) << dt;
    EXPECT_EQ(a.last_status(), "held_plan") << dt;
    EXPECT_EQ(held.velocity_mps, Eigen::Vector2d(plan[2 * step], plan[2 * step + 1])) << dt;
  }
  p.in.t_s = 10.3;
  EXPECT_TRUE(a.Command(p.in).solved);

  // A new threat in view forces a replan at once.
  p.in.t_s = 10.35;
  std::vector<engine::Threat> two = p.threats;
  two.push_back(MakeThreat({6.0, 1.0}, {-1.0, 0.0}, 0.5, 9));
  p.in.threats = two;
  EXPECT_TRUE(a.Command(p.in).solved);

  // Replan period 0: every call solves.
  config.replan_period_s = 0.0;
  MpcAvoider every{config};
  p.in.threats = p.threats;
  for (double t : {10.0, 10.025, 10.05}) {
    p.in.t_s = t;
    EXPECT_TRUE(every.Command(p.in).solved) << t;
  }
}

TEST(Mpc, PlansKeepTheirSeparationsPastTheHorizon) {
  // Random closing threats: with the default 3 terminal steps every plan Ipopt returns keeps its
  // separations with the last command held for 0.3 s past the horizon (checked by hand); without
  // them, some plans rest on a separation at the horizon's end and break it just after.
  MpcConfig with, without;
  without.terminal_steps = 0;
  MpcAvoider a{with}, b{without};
  int solved = 0, broken_without = 0;
  for (std::uint64_t k = 0; k < 80; ++k) {
    const Problem p = RandomProblem(1 + static_cast<int>(k % 3), 500 + k);
    for (MpcAvoider* av : {&a, &b}) {
      av->Reset();
      av->Command(p.in);
      if (av->last_status() != "Solve_Succeeded") continue;
      const int n = with.horizon_steps;
      const double broken = SeparationBroken(with, p.in, PredictByHand(with, p.in, av->last_plan().data(), n + 3), n + 3);
      if (av == &a) {
        ++solved;
        EXPECT_LT(broken, 1e-4) << "problem " << k;
      } else if (broken > 1e-3) {
        ++broken_without;
      }
    }
  }
  std::printf("  %d plans with terminal steps; %d without them break a separation past the horizon\n", solved, broken_without);
  EXPECT_GT(solved, 20);
  EXPECT_GT(broken_without, 2);
}

TEST(Mpc, AfterAFallbackIpoptStartsFromTheCommandApplied) {
  // First an object inside the required separation: the fallback, away from it at r_max. Then
  // one ahead that Ipopt must solve for, with no plan to warm-start from: the start holds the
  // command applied, not the pilot's, which flies at the object. Without warm starts, and at the
  // first solve of an encounter, it is the pilot's.
  std::vector<engine::Threat> inside = {MakeThreat({2.5, 0.0}, {-1.0, 0.0}, 1.0, 1)};
  std::vector<engine::Threat> ahead = {MakeThreat({6.0, 1.0}, {-1.0, 0.0}, 0.5, 2)};
  AvoiderInput in;
  in.uav_velocity_mps = {0.8, 0.0};
  in.pilot_velocity_mps = {1.2, 0.3};
  in.r_max_mps = 1.5;
  const Eigen::Vector2d pilot = in.pilot_velocity_mps;
  auto start_commands = [](const MpcAvoider& a, int n) {
    std::vector<Eigen::Vector2d> u;
    for (int k = 0; k < n; ++k)
      u.emplace_back(a.last_start()[static_cast<std::size_t>(2 * k)], a.last_start()[static_cast<std::size_t>(2 * k + 1)]);
    return u;
  };
  for (const bool warm : {true, false}) {
    MpcConfig cfg;
    cfg.warm_start = warm;
    MpcAvoider a{cfg};
    in.t_s = 0.0;
    in.threats = ahead;
    a.Command(in);
    ASSERT_GT(a.last_iterations(), 0) << a.last_status();  // Ipopt was asked
    for (const Eigen::Vector2d& u : start_commands(a, cfg.horizon_steps)) EXPECT_EQ(u, pilot) << "first solve";

    a.Reset();
    in.threats = inside;
    const AvoiderOutput fallback = a.Command(in);
    ASSERT_EQ(fallback.status, engine::SolveStatus::kFallback);
    ASSERT_GT((fallback.velocity_mps - pilot).norm(), 1.0);
    in.t_s = 0.05;
    in.threats = ahead;
    a.Command(in);
    ASSERT_GT(a.last_iterations(), 0) << a.last_status();
    for (const Eigen::Vector2d& u : start_commands(a, cfg.horizon_steps))
      EXPECT_EQ(u, warm ? fallback.velocity_mps : pilot) << warm;
  }
}

TEST(Mpc, APlanIsHeldWhileItsPredictedViolationIsWithinTheHoldTolerance) {
  // A plan resting on a separation, then the object moved on and found nearer by δ at the next
  // evaluation (the UAV's state as at the solve): the plan is held while the violation
  // predicted for it, computed here by hand over the steps the hold checks (N + E − 1 at half a
  // step's age), is within hold_tolerance_m, and replaced beyond.
  const MpcConfig cfg;  // hold_tolerance_m = 0.03
  const Eigen::Vector2d object(6.0, 1.0), velocity(-0.5, 0.0);
  AvoiderInput in;
  in.uav_velocity_mps = {0.8, 0.0};
  in.pilot_velocity_mps = {1.2, 0.3};
  in.r_max_mps = 1.5;
  int held = 0, replanned = 0;
  for (int i = 0; i <= 24; ++i) {
    const double delta = 0.01 * i;
    MpcAvoider a{cfg};
    std::vector<engine::Threat> t = {MakeThreat(object, velocity, 0.5, 1)};
    in.t_s = 10.0;
    in.threats = t;
    const AvoiderOutput first = a.Command(in);
    ASSERT_EQ(a.last_status(), "Solve_Succeeded");
    const std::vector<double> plan = a.last_plan();
    // Nearer along the line from the object to the plan at its closest approach.
    const int steps = cfg.horizon_steps + cfg.terminal_steps - 1;
    const std::vector<Eigen::Vector2d> p = PredictByHand(cfg, in, plan.data(), steps);
    int closest = 1;
    for (int k = 1; k <= steps; ++k) {
      const auto gap = [&](int j) { return (p[static_cast<std::size_t>(j - 1)] - object - (j * cfg.step_s) * velocity).norm(); };
      if (gap(k) < gap(closest)) closest = k;
    }
    const Eigen::Vector2d toward =
        (p[static_cast<std::size_t>(closest - 1)] - object - (closest * cfg.step_s) * velocity).normalized();
    t[0].position_m = object + 0.05 * velocity + delta * toward;  // moved on, and nearer
    in.t_s = 10.05;
    in.threats = t;
    const double broken = SeparationBroken(cfg, in, PredictByHand(cfg, in, plan.data(), steps), steps);
    if (std::abs(broken - cfg.hold_tolerance_m) < 1e-3) continue;  // too near the edge to say
    const AvoiderOutput next = a.Command(in);
    if (broken <= cfg.hold_tolerance_m) {
      ++held;
      EXPECT_EQ(a.last_status(), "held_plan") << delta << ": " << broken;
      EXPECT_EQ(next.velocity_mps, first.velocity_mps);
    } else {
      ++replanned;
      EXPECT_TRUE(next.solved) << delta << ": " << broken;
    }
  }
  std::printf("  %d held, %d replanned\n", held, replanned);
  EXPECT_GT(held, 2);
  EXPECT_GT(replanned, 2);
}

TEST(Mpc, ConfigIsValidated) {
  engine::Config c;
  c.avoider.sections["mpc"] = {{"horizon_step", 10}};
  try {
    MakeAvoider("mpc", c, "x.json");
    FAIL() << "accepted an unknown key";
  } catch (const engine::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("horizon_steps"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("x.json"), std::string::npos) << e.what();
  }
  c.avoider.sections["mpc"] = {{"response_time_s", 0.0}};
  EXPECT_THROW(MakeAvoider("mpc", c), engine::ConfigError);
  c.avoider.sections["mpc"] = {{"terminal_steps", -1}};
  EXPECT_THROW(MakeAvoider("mpc", c), engine::ConfigError);
  c.avoider.sections["mpc"] = {{"hold_tolerance_m", -0.01}};
  EXPECT_THROW(MakeAvoider("mpc", c), engine::ConfigError);
}

}  // namespace
}  // namespace saa::avoiders
