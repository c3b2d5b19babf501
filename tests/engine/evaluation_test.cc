#include "engine/evaluation.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "engine/supervisor.h"

namespace saa::engine {
namespace {

const ZonesConfig kZones;  // the paper's: γ4 1.5, γ3 11.5, γ2 21.5, γ1 30, τ 4 s
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Evaluation, HeadOnClosingObject) {
  // UAV (0,0) at (1,0) m/s; object (10,0) at (−1,0), λ = 1: R = 10, Ṙ = −2, σ = 0, σ̇ = 0,
  // R_d = 10 − 1.5 − 1 = 7.5, TTC = 7.5 / 2 = 3.75 s; d = 9 → zone A → threat.
  const Engagement e = Engage({0, 0}, {1, 0}, {10, 0}, {-1, 0}, 1.0, kZones, TtcModel::kPaper);
  EXPECT_DOUBLE_EQ(e.range_m, 10.0);
  EXPECT_DOUBLE_EQ(e.rd_m, 7.5);
  EXPECT_DOUBLE_EQ(e.los_rad, 0.0);
  EXPECT_DOUBLE_EQ(e.range_rate_mps, -2.0);
  EXPECT_DOUBLE_EQ(e.los_rate_radps, 0.0);
  EXPECT_DOUBLE_EQ(e.ttc_s, 3.75);
  EXPECT_EQ(e.zone, Zone::kA);
  EXPECT_TRUE(IsThreat(e, kZones));
  // Head-on, the first contact of the 2.5 m circles is at the same time.
  EXPECT_DOUBLE_EQ(Engage({0, 0}, {1, 0}, {10, 0}, {-1, 0}, 1.0, kZones, TtcModel::kFirstContact).ttc_s, 3.75);
}

TEST(Evaluation, CrossingObjectHasLineOfSightRateAndNoClosing) {
  // UAV at rest; object (0,10) moving (1,0): σ = π/2, Ṙ = 0, σ̇ = (v_y cos σ − v_x sin σ)/R = −0.1.
  const Engagement e = Engage({0, 0}, {0, 0}, {0, 10}, {1, 0}, 0.5, kZones, TtcModel::kPaper);
  EXPECT_NEAR(e.los_rad, M_PI / 2, 1e-15);
  EXPECT_NEAR(e.range_rate_mps, 0.0, 1e-15);
  EXPECT_NEAR(e.los_rate_radps, -0.1, 1e-15);
  EXPECT_EQ(e.ttc_s, kInf);
  EXPECT_EQ(e.zone, Zone::kA);  // d = 9.5
  EXPECT_TRUE(IsThreat(e, kZones));  // A is a threat whatever the TTC
}

TEST(Evaluation, ObjectAtRestInConflictZoneBecomesAThreatOnlyBelowTau) {
  // UAV flying (2,0) at a pole 20 m ahead (λ = 1): d = 19 → C; R_d = 17.5, TTC = 8.75 s > 4 s.
  Engagement e = Engage({0, 0}, {2, 0}, {20, 0}, {0, 0}, 1.0, kZones, TtcModel::kPaper);
  EXPECT_EQ(e.zone, Zone::kC);
  EXPECT_DOUBLE_EQ(e.ttc_s, 8.75);
  EXPECT_FALSE(IsThreat(e, kZones));
  // At 5 m/s: TTC = 3.5 s < 4 s.
  e = Engage({0, 0}, {5, 0}, {20, 0}, {0, 0}, 1.0, kZones, TtcModel::kPaper);
  EXPECT_DOUBLE_EQ(e.ttc_s, 3.5);
  EXPECT_TRUE(IsThreat(e, kZones));
}

TEST(Evaluation, RecedingObjectHasInfiniteTtc) {
  const Engagement e = Engage({0, 0}, {1, 0}, {15, 0}, {3, 0}, 1.0, kZones, TtcModel::kPaper);
  EXPECT_DOUBLE_EQ(e.range_rate_mps, 2.0);
  EXPECT_EQ(e.ttc_s, kInf);
  EXPECT_EQ(e.zone, Zone::kC);
  EXPECT_FALSE(IsThreat(e, kZones));
}

TEST(Evaluation, ZoneBoundariesBelongToTheInnerZone) {
  EXPECT_EQ(ZoneOf(1.5, kZones), Zone::kOmega);   // d ≤ γ4 (Eq. 18)
  EXPECT_EQ(ZoneOf(1.5000001, kZones), Zone::kA);
  EXPECT_EQ(ZoneOf(11.5, kZones), Zone::kA);      // γ4 < d ≤ γ3
  EXPECT_EQ(ZoneOf(21.5, kZones), Zone::kC);
  EXPECT_EQ(ZoneOf(30.0, kZones), Zone::kD);
  EXPECT_EQ(ZoneOf(30.0000001, kZones), Zone::kOutside);
  // An object whose periphery is exactly γ3 away: in A, so a threat.
  const Engagement e = Engage({0, 0}, {0, 0}, {12.5, 0}, {0, 0}, 1.0, kZones, TtcModel::kPaper);
  EXPECT_EQ(e.zone, Zone::kA);
  EXPECT_TRUE(IsThreat(e, kZones));
}

TEST(Evaluation, PaperTtcAlarmsForAnObjectThatPassesClearFirstContactDoesNot) {
  // Object 15 m ahead, 6 m to the side, flying straight past at 4 m/s: miss distance 6 m > 2.5 m.
  const Engagement paper = Engage({0, 0}, {0, 0}, {15, 6}, {-4, 0}, 1.0, kZones, TtcModel::kPaper);
  const Engagement exact = Engage({0, 0}, {0, 0}, {15, 6}, {-4, 0}, 1.0, kZones, TtcModel::kFirstContact);
  EXPECT_LT(paper.ttc_s, 4.0);
  EXPECT_TRUE(IsThreat(paper, kZones));
  EXPECT_EQ(exact.ttc_s, kInf);
  EXPECT_FALSE(IsThreat(exact, kZones));
}

TEST(Evaluation, FirstContactTimeSolvesTheQuadratic) {
  // Relative (10, 2) closing at (−2, 0), ρ = 2.5: |(10 − 2t, 2)| = 2.5 → t = (10 − 1.5) / 2.
  EXPECT_DOUBLE_EQ(FirstContactTime({10, 2}, {-2, 0}, 2.5), 4.25);
  EXPECT_EQ(FirstContactTime({1, 0}, {5, 0}, 2.5), 0.0);  // overlapping now
  EXPECT_EQ(FirstContactTime({10, 0}, {0, 0}, 2.5), kInf);
}

TEST(Supervisor, PaperHandback) {
  Supervisor s{SupervisorConfig{}};
  EXPECT_EQ(s.Update(0.0, false, true), Mode::kPilot);  // objects in D alone do not trigger
  EXPECT_EQ(s.Update(1.0, true, true), Mode::kAvoid);
  EXPECT_EQ(s.Update(2.0, false, true), Mode::kCoast);  // no threat, still within D
  EXPECT_EQ(s.Update(3.0, true, true), Mode::kAvoid);   // a new threat
  EXPECT_EQ(s.Update(4.0, false, true), Mode::kCoast);
  EXPECT_EQ(s.Update(5.0, false, false), Mode::kPilot);  // D clear: hand back
  EXPECT_EQ(s.Update(6.0, false, true), Mode::kPilot);
  EXPECT_EQ(s.Update(7.0, true, true), Mode::kAvoid);
  EXPECT_EQ(s.Update(8.0, false, false), Mode::kPilot);  // straight back when D is clear
}

TEST(Supervisor, HoverHandbackBrakesFirst) {
  Supervisor s{SupervisorConfig{Handback::kHover, 2.0}};
  s.Update(0.0, true, true);
  EXPECT_EQ(s.Update(1.0, false, false), Mode::kCoast);
  EXPECT_TRUE(s.hovering());
  EXPECT_EQ(s.Update(2.9, false, false), Mode::kCoast);
  EXPECT_EQ(s.Update(3.0, false, false), Mode::kPilot);
  EXPECT_FALSE(s.hovering());
}

}  // namespace
}  // namespace saa::engine
