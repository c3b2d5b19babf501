#include "avoiders/vo.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "engine/evaluation.h"
#include "engine/rng.h"

namespace saa::avoiders {
namespace {

double Det(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
bool Admits(const VoAvoider::Line& l, const Eigen::Vector2d& v, double tol = 0.0) {
  return Det(l.direction, v - l.point) >= -tol;
}

// Smallest distance between two points over [0, τ]: relative position p, relative velocity v.
double MinDistance(const Eigen::Vector2d& p, const Eigen::Vector2d& v, double tau) {
  const double t = v.squaredNorm() > 0 ? std::clamp(-p.dot(v) / v.squaredNorm(), 0.0, tau) : 0.0;
  return (p + t * v).norm();
}

struct Rng {
  engine::CounterRng rng;
  std::uint64_t j = 0;
  double operator()(double lo, double hi) { return lo + (hi - lo) * engine::UniformOpen01(rng.Words(0, j++)[0]); }
};

TEST(Vo, OrcaHalfPlaneExcludesEveryVelocityThatCollidesWithinTheHorizon) {
  // Brute force: for random geometries, every velocity on a grid that the half-plane admits
  // keeps the circles apart for τ; and just across the line, inside VO^τ, they touch.
  const VoConfig c;
  const VoAvoider vo(c);
  Rng u{engine::CounterRng(4, 0, engine::Stream::kGeometry)};
  int crossings = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double bearing = u(-3.14, 3.14), range = u(3.0, 15.0), radius = u(1.5, 3.0);
    const Eigen::Vector2d p = range * Eigen::Vector2d(std::cos(bearing), std::sin(bearing));  // object − UAV
    const Eigen::Vector2d v_uav(u(-1.5, 1.5), u(-1.5, 1.5)), v_obj(u(-3, 3), u(-3, 3));
    const VoAvoider::Line l = vo.OrcaLine(p, v_uav, v_obj, radius);
    for (double x = -4; x <= 4; x += 0.1) {
      for (double y = -4; y <= 4; y += 0.1) {
        const Eigen::Vector2d v(x, y);
        if (Admits(l, v, -1e-9)) {  // strictly admitted: no contact within τ
          EXPECT_GE(engine::FirstContactTime(-p, v - v_obj, radius), c.time_horizon_s - 1e-9) << trial;
        }
      }
    }
    // The line's point is on the boundary of VO^τ: a step into the excluded side collides
    // within τ (ORCA's u is the smallest change, so the half-plane is tight there).
    const Eigen::Vector2d inward(-l.direction.y(), l.direction.x());  // admissible side
    const double t_in = engine::FirstContactTime(-p, l.point - 1e-4 * inward - v_obj, radius);
    EXPECT_LT(t_in, c.time_horizon_s + 1e-6) << trial;
    crossings += t_in < c.time_horizon_s;
  }
  EXPECT_GT(crossings, 150);
}

TEST(Vo, LinearProgramMatchesBruteForce) {
  Rng u{engine::CounterRng(5, 0, engine::Stream::kGeometry)};
  int feasible_cases = 0, infeasible_cases = 0;
  for (int trial = 0; trial < 300; ++trial) {
    const int n = 1 + trial % 6;
    std::vector<VoAvoider::Line> lines(static_cast<std::size_t>(n));
    for (auto& l : lines) {
      const double a = u(-3.14, 3.14);
      l.direction = {std::cos(a), std::sin(a)};
      l.point = {u(-2, 2), u(-2, 2)};
    }
    const Eigen::Vector2d pref(u(-2, 2), u(-2, 2));
    const double radius = 1.5;
    Eigen::Vector2d v;
    const bool feasible = VoAvoider::Solve(lines, radius, pref, v);
    EXPECT_LE(v.norm(), radius + 1e-9);
    // Brute force on a 1 cm grid over the disk.
    double best = std::numeric_limits<double>::infinity(), least_violation = std::numeric_limits<double>::infinity();
    for (double x = -radius; x <= radius; x += 0.01) {
      for (double y = -radius; y <= radius; y += 0.01) {
        const Eigen::Vector2d w(x, y);
        if (w.norm() > radius) continue;
        double violation = 0.0;
        for (const auto& l : lines) violation = std::max(violation, -Det(l.direction, w - l.point));
        least_violation = std::min(least_violation, violation);
        if (violation == 0.0) best = std::min(best, (w - pref).norm());
      }
    }
    if (feasible) {
      ++feasible_cases;
      for (const auto& l : lines) EXPECT_TRUE(Admits(l, v, 1e-9)) << trial;
      EXPECT_LE((v - pref).norm(), best + 0.015) << trial;  // optimal to the grid's resolution
    } else {
      ++infeasible_cases;
      EXPECT_EQ(best, std::numeric_limits<double>::infinity()) << trial << ": the grid found an admissible point";
      double violation = 0.0;
      for (const auto& l : lines) violation = std::max(violation, -Det(l.direction, v - l.point));
      EXPECT_LE(violation, least_violation + 1e-9) << trial;  // least largest violation
    }
  }
  EXPECT_GT(feasible_cases, 50);
  EXPECT_GT(infeasible_cases, 20);
}

TEST(Vo, CommandAvoidsAHeadOnAndCountsInfeasibleSolves) {
  VoAvoider vo{VoConfig{}};
  std::vector<engine::Track> tracks(1);
  tracks[0].position_m = {10.0, 0.0};
  tracks[0].velocity_mps = {-1.5, 0.0};
  tracks[0].radius_m = 0.5;
  tracks[0].confirmed = true;
  AvoiderInput in;
  in.uav_velocity_mps = {1.5, 0.0};
  in.pilot_velocity_mps = {1.5, 0.0};
  in.r_max_mps = 1.5;
  in.tracks = tracks;
  const AvoiderOutput out = vo.Command(in);
  EXPECT_EQ(out.status, engine::SolveStatus::kOk);
  // The new relative velocity misses the object within τ (it grazes the cone: the admissible
  // velocity nearest the pilot's lies on its boundary).
  EXPECT_GE(MinDistance(tracks[0].position_m, tracks[0].velocity_mps - out.velocity_mps, VoConfig{}.time_horizon_s),
            in.uav_radius_m + 0.5 + VoConfig{}.margin_m - 1e-9);
  EXPECT_GT(std::abs(out.velocity_mps.y()), 0.3);  // by turning, not by stopping
  // Surrounded by fast objects closing from every side: no admissible velocity.
  tracks.clear();
  for (int i = 0; i < 8; ++i) {
    engine::Track t;
    const double a = i * std::numbers::pi / 4;
    t.position_m = 4.5 * Eigen::Vector2d(std::cos(a), std::sin(a));
    t.velocity_mps = -3.0 * Eigen::Vector2d(std::cos(a), std::sin(a));
    t.radius_m = 0.5;
    t.confirmed = true;
    tracks.push_back(t);
  }
  in.tracks = tracks;
  EXPECT_EQ(vo.Command(in).status, engine::SolveStatus::kFallback);
  EXPECT_EQ(vo.solver_statuses()[0].count, 1);
  EXPECT_EQ(vo.solver_statuses()[1].count, 1);
  vo.Reset();
  EXPECT_EQ(vo.solver_statuses()[1].count, 0);
}

}  // namespace
}  // namespace saa::avoiders
