#include "avoiders/guidance.h"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "engine/angles.h"
#include "engine/rng.h"

namespace saa::avoiders {
namespace {

constexpr double kPi = std::numbers::pi;

// A random threat set: 1–5 objects around the UAV, 2–25 m away, moving up to 4 m/s.
GuidanceProblem RandomProblem(std::uint64_t k, double& psi0) {
  const engine::CounterRng rng(11, k, engine::Stream::kGeometry);
  std::uint64_t j = 0;
  auto word = [&] { return rng.Words(0, j++)[0]; };
  auto uniform = [&](double lo, double hi) { return lo + (hi - lo) * engine::UniformOpen01(word()); };
  GuidanceProblem p;
  p.n = 1 + static_cast<int>(word() % 5);
  psi0 = uniform(-kPi, kPi);
  for (int i = 0; i < p.n; ++i) {
    p.sigma[i] = uniform(-kPi, kPi);
    const double speed = uniform(0, 4), heading = uniform(-kPi, kPi);
    p.a[i] = speed * std::sin(heading - p.sigma[i]);
    p.b[i] = speed * std::cos(heading - p.sigma[i]);
    p.range[i] = uniform(2, 25);
    p.w_range[i] = 1.0;
    p.w_sigma[i] = uniform(0.5, 10.0);
  }
  return p;
}

double GridMax(const GuidanceProblem& p, double r_max, double psi0, int nr, int npsi, double& r_at, double& psi_at) {
  double best = -1e300;
  for (int i = 0; i <= nr; ++i) {
    const double r = r_max * i / nr;
    for (int k = 0; k <= npsi; ++k) {
      const double psi = psi0 - kPi / 2 + kPi * k / npsi;
      if (const double v = p.Value(r, psi); v > best) best = v, r_at = r, psi_at = psi;
    }
  }
  return best;
}

TEST(Guidance, GlobalOptimumAgainstDenseGridOn200RandomThreatSets) {
  GuidanceAvoider nlopt{GuidanceConfig{}};
  GuidanceConfig exact_config;
  exact_config.solver = GuidanceConfig::Solver::kExact;
  GuidanceAvoider exact{exact_config};
  const double r_max = 1.5;
  int r_zero = 0;
  for (std::uint64_t k = 0; k < 200; ++k) {
    double psi0 = 0.0;
    const GuidanceProblem p = RandomProblem(k, psi0);
    const GuidanceAvoider::Solution s = nlopt.Solve(p, r_max, psi0);
    // Bounds.
    ASSERT_GE(s.r, 0.0);
    ASSERT_LE(s.r, r_max);
    ASSERT_GE(s.psi, psi0 - kPi / 2 - 1e-12);
    ASSERT_LE(s.psi, psi0 + kPi / 2 + 1e-12);
    EXPECT_NEAR(s.value, p.Value(s.r, s.psi), 1e-12);
    // Dense grid (41 speeds × 3601 headings, 0.05° apart), then a fine grid around its best:
    // neither may beat the solver by more than 1e-6 relative.
    double r_at = 0, psi_at = 0;
    const double coarse = GridMax(p, r_max, psi0, 40, 3600, r_at, psi_at);
    double fine = coarse;
    for (int i = -20; i <= 20; ++i) {
      for (int j = -20; j <= 20; ++j) {
        const double r = std::clamp(r_at + i * r_max / 40 / 20, 0.0, r_max);
        const double psi = std::clamp(psi_at + j * (kPi / 3600) / 20, psi0 - kPi / 2, psi0 + kPi / 2);
        fine = std::max(fine, p.Value(r, psi));
      }
    }
    const double scale = std::max(1.0, std::abs(fine));
    EXPECT_GE(s.value, fine - 1e-6 * scale) << "set " << k << ": solver " << s.value << " < grid " << fine;
    // The closed-form variant agrees.
    EXPECT_NEAR(exact.Solve(p, r_max, psi0).value, s.value, 1e-9 * scale) << "set " << k;
    r_zero += s.r == 0.0;
  }
  RecordProperty("sets_with_r_zero_optimum", r_zero);
}

// One object, weights ζ = ζ/η · η with η = 1.
GuidanceProblem One(double sigma, Eigen::Vector2d v_object, double range, double zeta = 6.25) {
  GuidanceProblem p;
  p.n = 1;
  p.sigma[0] = sigma;
  p.a[0] = -v_object.x() * std::sin(sigma) + v_object.y() * std::cos(sigma);
  p.b[0] = v_object.x() * std::cos(sigma) + v_object.y() * std::sin(sigma);
  p.range[0] = range;
  p.w_range[0] = 1.0;
  p.w_sigma[0] = zeta;
  return p;
}

TEST(Guidance, StaticObjectDeadAheadIsAvoidedAbeamAtFullSpeed) {
  // σ = ψ0: J(r, ψ) = ζ r |sin(ψ − σ)| / R − r cos(ψ − σ): the maximum is at r_max, ψ = ψ0 ± π/2.
  GuidanceAvoider g{GuidanceConfig{}};
  const GuidanceAvoider::Solution s = g.Solve(One(0.3, {0, 0}, 10.0), 1.5, 0.3);
  EXPECT_DOUBLE_EQ(s.r, 1.5);
  EXPECT_NEAR(std::abs(s.psi - 0.3), kPi / 2, 1e-9);
  EXPECT_NEAR(s.value, 6.25 * 1.5 / 10.0, 1e-12);
}

TEST(Guidance, OnlyPiecesThatCanHoldTheAnswerAreSearched) {
  // A static object dead ahead, ψ0 = σ = 0: the kink at ψ = 0 splits the box in two pieces, and
  // on each J = ζ r |sin ψ| / R − r cos ψ rises all the way to the box end. Its sinusoid peaks at
  // ±atan2(ζ/R, −1), outside both: the answer is a box end, scored with the cuts (one
  // evaluation at r = 0 and three cuts), and NLopt is not asked.
  GuidanceAvoider g{GuidanceConfig{}};
  const GuidanceProblem p = One(0.0, {0, 0}, 10.0);
  const GuidanceAvoider::Solution ahead = g.Solve(p, 1.5, 0.0);
  EXPECT_EQ(ahead.evaluations, 4);
  EXPECT_EQ(std::abs(ahead.psi), kPi / 2);
  EXPECT_DOUBLE_EQ(ahead.value, 6.25 * 1.5 / 10.0);
  // Centred on ψ0 = π/2, the box [0, π] is one piece, which holds the peak ψ* = atan2(ζ/R, −1):
  // NLopt searches it and finds ψ*.
  const GuidanceAvoider::Solution turned = g.Solve(p, 1.5, kPi / 2);
  EXPECT_GT(turned.evaluations, 3);
  EXPECT_NEAR(turned.psi, std::atan2(6.25 / 10.0, -1.0), 1e-7);
  EXPECT_NEAR(turned.value, 1.5 * std::hypot(6.25 / 10.0, 1.0), 1e-12);
}

TEST(Guidance, ObjectAbeamIsLeftBehind) {
  // An object at rest abeam (σ = ψ0 + π/2) on the edge of the box: fly away from it, inside the box.
  GuidanceAvoider g{GuidanceConfig{}};
  const GuidanceAvoider::Solution s = g.Solve(One(kPi / 2, {0, 0}, 5.0), 1.5, 0.0);
  EXPECT_DOUBLE_EQ(s.r, 1.5);
  EXPECT_GE(s.psi, -kPi / 2 - 1e-12);
  EXPECT_LE(s.psi, kPi / 2 + 1e-12);
  // Ṙ = −1.5 cos(ψ − π/2) = −1.5 sin ψ > 0: heading to the side away from the object.
  EXPECT_LT(s.psi, 0.0);
}

TEST(Guidance, HoveringUavAndZeroRMax) {
  // r_max = 0: only hovering is feasible.
  GuidanceAvoider g{GuidanceConfig{}};
  const GuidanceAvoider::Solution s = g.Solve(One(0.0, {-2, 0}, 8.0), 0.0, 0.0);
  EXPECT_EQ(s.r, 0.0);
  EXPECT_TRUE(std::isfinite(s.psi));
  // Through the avoider interface, from a UAV at rest: a finite command within r_max.
  engine::Threat t;
  t.position_m = {8, 0};
  t.velocity_mps = {-2, 0};
  t.radius_m = 1;
  t.engagement = engine::Engage({0, 0}, {0, 0}, t.position_m, t.velocity_mps, 1.0, engine::ZonesConfig{},
                                engine::TtcModel::kPaper);
  AvoiderInput in;
  in.r_max_mps = 1.5;
  in.threats = std::span<const engine::Threat>(&t, 1);
  const AvoiderOutput out = g.Command(in);
  EXPECT_TRUE(out.velocity_mps.allFinite());
  EXPECT_LE(out.velocity_mps.norm(), 1.5 + 1e-12);
  EXPECT_EQ(out.status, engine::SolveStatus::kOk);
  EXPECT_GT(out.evaluations, 0);
}

TEST(Guidance, WeightsFollowTheConfigAndUrgency) {
  GuidanceConfig c;
  c.zeta_over_eta = 3.0;
  c.eta = 2.0;
  c.urgency = GuidanceConfig::Urgency::kInverseTtc;
  GuidanceAvoider g{c};
  engine::Threat t;
  t.engagement.range_m = 10;
  t.engagement.ttc_s = 2.0;  // τ / TTC = 2
  AvoiderInput in;
  in.threats = std::span<const engine::Threat>(&t, 1);
  GuidanceProblem p;
  g.BuildProblem(in, p);
  EXPECT_DOUBLE_EQ(p.w_range[0], 2.0 * 2.0);
  EXPECT_DOUBLE_EQ(p.w_sigma[0], 2.0 * 3.0 * 2.0);
}

}  // namespace
}  // namespace saa::avoiders
