#include "runner/cause.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "engine/angles.h"
#include "engine/simulation.h"
#include "runner/executor.h"
#include "sampler/sampler.h"

namespace saa::runner {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

engine::Snapshot At(Eigen::Vector2d uav, Eigen::Vector2d object, Eigen::Vector2d object_velocity, double radius) {
  engine::Snapshot s;
  s.t_s = 0.0;
  s.uav_position_m = uav, s.uav_velocity_mps = Eigen::Vector2d::Zero(), s.uav_yaw_rad = 0.0;
  s.object_position_m = object, s.object_velocity_mps = object_velocity, s.object_radius_m = radius;
  return s;
}

// Clearance over τ in [0, H] of a UAV holding velocity v: the least centre distance minus R,
// from the closed-form closest point of a segment, not from the velocity obstacle.
double Clearance(const engine::Snapshot& s, const Eigen::Vector2d& v, double radius, double horizon) {
  const Eigen::Vector2d d0 = s.uav_position_m - s.object_position_m, w = v - s.object_velocity_mps;
  const double ww = w.squaredNorm();
  const double tau = ww > 0.0 ? std::clamp(-d0.dot(w) / ww, 0.0, horizon) : 0.0;
  return (d0 + w * tau).norm() - radius;
}

// A head-on object at speed u from distance L, no horizon: the cone's edge is u sin α from
// "hover", sin α = R / L (R = γ4 + λ).
TEST(EscapeSpeed, HeadOnIsTheSpeedTimesTheConesHalfAngle) {
  const engine::Snapshot s = At({0, 0}, {20, 0}, {-6, 0}, 1.0);
  EXPECT_NEAR(EscapeSpeed(s, 1.5, 0.0, kInf), 6.0 * 2.5 / 20.0, 1e-12);
  EXPECT_NEAR(EscapeSpeed(s, 1.5, 0.5, kInf), 6.0 * 3.0 / 20.0, 1e-12) << "a margin widens the cone";
  // It cannot arrive within 2 s (17.5 m at 6 m/s takes 2.9 s): hovering is enough.
  EXPECT_EQ(EscapeSpeed(s, 1.5, 0.0, 2.0), 0.0);
  // A static object never reaches a hovering UAV; one inside the reach already cannot be escaped.
  EXPECT_EQ(EscapeSpeed(At({0, 0}, {3, 0}, {0, 0}, 1.0), 1.5, 0.0, kInf), 0.0);
  EXPECT_EQ(EscapeSpeed(At({0, 0}, {2, 0}, {0, 0}, 1.0), 1.5, 0.0, kInf), kInf);
  // Passing 5 m clear on a straight path: hovering keeps clear.
  EXPECT_EQ(EscapeSpeed(At({0, 0}, {20, 5}, {-6, 0}, 1.0), 1.5, 0.0, kInf), 0.0);
}

// Against brute force: on a fine grid of held velocities, the slowest that stays clear (by the
// closed-form clearance) is no slower than the exact escape speed and no more than a grid cell
// faster; and every velocity slower than the escape speed collides.
TEST(EscapeSpeed, AgreesWithTheSlowestClearVelocityOnAGrid) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0), rad(0.2, 2.0), hor(0.5, 12.0);
  int cases = 0, finite_horizon = 0;
  for (int trial = 0; trial < 150; ++trial) {
    // Mostly on a collision course: aimed at the UAV, give or take a few degrees.
    const double bearing = 2.0 * std::numbers::pi * unit(rng), distance = 4.0 + 16.0 * unit(rng);
    const double object_speed = 0.5 + 5.5 * unit(rng), aim = bearing + std::numbers::pi + 0.4 * (unit(rng) - 0.5);
    const engine::Snapshot s = At({0, 0}, {distance * std::cos(bearing), distance * std::sin(bearing)},
                                  {object_speed * std::cos(aim), object_speed * std::sin(aim)}, rad(rng));
    const double horizon = trial % 3 == 0 ? kInf : hor(rng), radius = 1.5 + s.object_radius_m;
    const double exact = EscapeSpeed(s, 1.5, 0.0, horizon);
    if (!std::isfinite(exact) || exact == 0.0) continue;  // inside already, or hovering is clear
    ++cases, finite_horizon += std::isfinite(horizon);
    constexpr double kStep = 0.02, kMax = 8.0;
    double slowest = kInf;
    for (double vx = -kMax; vx <= kMax; vx += kStep) {
      for (double vy = -kMax; vy <= kMax; vy += kStep) {
        const Eigen::Vector2d v(vx, vy);
        const double speed = v.norm();
        const bool clear = Clearance(s, v, radius, horizon) >= 0.0;
        if (clear) slowest = std::min(slowest, speed);
        if (speed < exact * (1.0 - 1e-9)) {
          ASSERT_FALSE(clear) << trial << ": " << vx << ", " << vy << " below " << exact;
        }
      }
    }
    if (exact < kMax - 1.0) {
      EXPECT_LE(slowest, exact + kStep * std::sqrt(2.0)) << trial;
    }
  }
  EXPECT_GT(cases, 40);
  EXPECT_GT(finite_horizon, 20);
}

// The constructed scenarios: a UAV hovering at the origin facing north, one object, and the
// stack that lets exactly one rule of the decision list apply.
engine::Config Scene(double duration_s) {
  engine::Config c;
  c.scenario.duration_s = duration_s;
  c.scenario.uav.position_m = Eigen::Vector2d::Zero();
  c.scenario.uav.velocity_mps = Eigen::Vector2d::Zero();
  c.scenario.uav.yaw_deg = 0.0;
  c.scenario.pilot.model = engine::PilotModel::kConstant;
  c.scenario.pilot.velocity_mps = Eigen::Vector2d::Zero();
  c.scenario.objects.clear();
  return c;
}

EncounterRecord Fly(const engine::Config& c, engine::Avoider* avoider = nullptr) {
  engine::Simulation sim(c, avoider);
  sim.Run();
  return RecordOf(c, sim.metrics(), 0, 0, sampler::kDefaultNearMissM);
}

void ExpectCause(const EncounterRecord& r, Cause cause, std::string_view detail) {
  EXPECT_TRUE(r.collision) << RecordToJson(r, {"none"}).dump();
  EXPECT_EQ(r.cause, ToString(cause)) << "detail " << r.cause_detail;
  EXPECT_EQ(r.cause_detail, detail);
  EXPECT_EQ(r.object, 1);
}

// Flies the pilot's command but reports every solve as a fallback.
class FallingBack : public engine::Avoider {
 public:
  std::string_view name() const override { return "falling_back"; }
  engine::AvoiderOutput Command(const engine::AvoiderInput& in) override {
    engine::AvoiderOutput out;
    out.velocity_mps = in.pilot_velocity_mps;
    out.status = engine::SolveStatus::kFallback;
    return out;
  }
};

TEST(Cause, SolverWhenTheAvoiderFellBackBeforeTheContact) {
  engine::Config c = Scene(12.0);
  c.scenario.objects.push_back({{20, 0}, {-3, 0}, 1.0});
  FallingBack avoider;
  const EncounterRecord r = Fly(c, &avoider);
  ExpectCause(r, Cause::kSolver, "fallback");
  EXPECT_LE(r.first_fallback_s, r.first_collision_s);
  EXPECT_GT(r.solver_failures, 0);
}

TEST(Cause, SolverWhenTheRunDivergedOrFailed) {
  sampler::CampaignConfig c = sampler::DefaultCampaign();
  c.inject_divergence = {3};
  const std::optional<EncounterRecord> diverged = RunEncounter(sampler::SampleEncounter(c, 3), 3, 0);
  ASSERT_TRUE(diverged);
  EXPECT_EQ(diverged->outcome, Outcome::kDiverged);
  EXPECT_EQ(diverged->cause, "solver");
  EXPECT_EQ(diverged->cause_detail, "diverged");
  engine::Config unknown = sampler::SampleEncounter(c, 4);
  unknown.avoider.name = "no_such_avoider";
  const std::optional<EncounterRecord> error = RunEncounter(unknown, 4, 0);
  ASSERT_TRUE(error);
  EXPECT_EQ(error->outcome, Outcome::kError);
  EXPECT_EQ(error->cause, "solver");
  EXPECT_EQ(error->cause_detail, "error");
}

TEST(Cause, NeverTrackedOutOfRangeWhenTheLidarReachesLessThanOmega) {
  engine::Config c = Scene(12.0);
  c.perception.lidar.range_max_m = 1.0;  // shorter than γ4 = 1.5 m: contact comes first
  c.scenario.objects.push_back({{20, 0}, {-3, 0}, 1.0});
  const EncounterRecord r = Fly(c);
  ExpectCause(r, Cause::kNeverTracked, "out_of_range");
  EXPECT_TRUE(std::isnan(r.first_in_range_s) || r.first_in_range_s > r.first_collision_s);
}

TEST(Cause, NeverTrackedInTheBlindSectorWhenItClosesFromBehind) {
  engine::Config c = Scene(15.0);
  c.scenario.objects.push_back({{-25, 0}, {3, 0}, 1.0});  // due south, the UAV faces north
  const EncounterRecord r = Fly(c);
  ExpectCause(r, Cause::kNeverTracked, "blind_sector");
  EXPECT_LT(r.first_in_range_s, r.first_collision_s) << "in range, but never in view";
  EXPECT_NEAR(std::abs(r.approach_bearing_deg), 180.0, 1e-6);
}

TEST(Cause, NeverTrackedWithoutReturnsWhenEveryBeamDropsOut) {
  engine::Config c = Scene(15.0);
  c.perception.lidar.dropout_probability = 1.0 - 1e-12;
  c.scenario.objects.push_back({{25, 0}, {-3, 0}, 1.0});  // dead ahead, in view throughout
  const EncounterRecord r = Fly(c);
  ExpectCause(r, Cause::kNeverTracked, "no_returns");
  EXPECT_LT(r.first_in_view_s, r.first_collision_s);
  EXPECT_TRUE(std::isnan(r.first_return_s));
}

TEST(Cause, NeverTrackedUnconfirmedWhenItArrivesFasterThanConfirmation) {
  engine::Config c = Scene(5.0);
  c.perception.lidar.range_max_m = 10.0;
  c.perception.tracking.confirm_hits = c.perception.tracking.confirm_window = 31;  // 0.775 s of scans
  c.scenario.objects.push_back({{20, 0}, {-15, 0}, 1.0});                          // 8.5 m in range to contact: 0.57 s
  const EncounterRecord r = Fly(c);
  ExpectCause(r, Cause::kNeverTracked, "unconfirmed");
  EXPECT_LT(r.first_return_s, r.first_collision_s);
}

// The UAV flies north with an object to its east flying west, seen and tracked; at 2 s the
// pilot turns west, the object is then dead astern in the blind sector, its track is dropped
// after the 2 s memory, and it overtakes.
TEST(Cause, TrackLostInTheBlindSectorAfterThePilotTurnsAway) {
  engine::Config c = Scene(20.0);
  c.scenario.uav.velocity_mps = {1, 0};
  c.scenario.pilot.model = engine::PilotModel::kSchedule;
  c.scenario.pilot.steps = {{0.0, {1, 0}}, {2.0, {0, -1}}};
  c.scenario.objects.push_back({{2.0, 25.0}, {0, -3}, 0.5});
  const EncounterRecord r = Fly(c);
  ExpectCause(r, Cause::kTrackLost, "blind_sector");
  EXPECT_LT(r.first_confirmed_s, 2.0);
  EXPECT_LT(r.last_confirmed_s, r.first_collision_s - c.perception.tracking.memory_s);
  EXPECT_FALSE(r.in_view_at_contact);
  EXPECT_GT(std::abs(r.bearing_at_contact_deg), 135.0) << "outside the 270° field of view";
}

// Ground truth, evaluated once a second, with zones A and C 0.1 m thin and τ 10 ms: a 5 m/s
// object jumps from outside C to Ω between two evaluations, and is never a threat.
TEST(Cause, NoAlertWhenTheEvaluationNeverCallsItAThreat) {
  engine::Config c = Scene(12.0);
  c.perception.mode = engine::PerceptionMode::kGroundTruth;
  c.evaluation.rate_hz = 1.0;
  c.zones.gamma3_m = 1.6, c.zones.gamma2_m = 1.7, c.zones.ttc_threshold_s = 0.01;
  c.scenario.objects.push_back({{22.3, 0}, {-5, 0}, 1.0});
  const EncounterRecord r = Fly(c);
  ExpectCause(r, Cause::kNoAlert, "");
  EXPECT_EQ(r.first_confirmed_s, 0.0);
  EXPECT_GT(r.first_threat_s, r.first_collision_s) << "a threat only once inside Ω";
}

// Zones shrunk so the alert comes at 2.5 m with a 6 m/s object head-on: no speed within
// r_max = 1.5 m/s gets out of its way.
TEST(Cause, UnescapableWhenTheAlertComesTooLateForRMax) {
  engine::Config c = Scene(8.0);
  c.perception.mode = engine::PerceptionMode::kGroundTruth;
  c.zones.gamma3_m = 2.5, c.zones.gamma2_m = 3.0, c.zones.ttc_threshold_s = 0.3;
  c.scenario.objects.push_back({{25, 0}, {-6, 0}, 1.0});
  const EncounterRecord r = Fly(c);
  ExpectCause(r, Cause::kUnescapable, "");
  EXPECT_GT(r.escape_speed_mps, c.avoider.r_max_mps);
  EXPECT_LT(r.warning_time_s, 0.5);
  // With the paper's zones the alert comes seconds earlier and a sidestep would do.
  c.zones = engine::ZonesConfig{};
  const EncounterRecord early = Fly(c);
  ExpectCause(early, Cause::kAvoider, "");
  EXPECT_LE(early.escape_speed_mps, c.avoider.r_max_mps);
  EXPECT_GT(early.warning_time_s, 2.0);
}

TEST(Cause, AvoiderWhenTrackedAlertedAndEscapableInAvoid) {
  engine::Config c = Scene(12.0);
  c.scenario.objects.push_back({{25, 0}, {-3, 0}, 1.0});
  const EncounterRecord r = Fly(c);  // the pilot's command in AVOID: avoider "none"
  ExpectCause(r, Cause::kAvoider, "");
  EXPECT_EQ(r.mode_at_contact, "AVOID");
  EXPECT_TRUE(r.tracked_at_contact);
  EXPECT_LT(r.escape_speed_mps, 1.0);
}

// The decision list's order, on records built by hand: each rule applies only when every rule
// before it does not. COAST and PILOT at a contact need the evaluation's picture to have missed
// the object in Ω (a tracked object in A is always a threat), which takes a track a whole zone
// off or a contact between two evaluations; they are checked on records, not flights.
TEST(Cause, TheFirstRuleThatAppliesNamesTheCause) {
  EncounterRecord r;
  r.collision = true, r.object = 1, r.first_collision_s = 10.0, r.object_closest_s = 10.4;
  r.first_in_range_s = 2.0, r.first_in_view_s = 2.0, r.first_return_s = 2.1, r.first_confirmed_s = 2.2;
  r.tracked_at_contact = true, r.in_view_at_contact = true, r.first_threat_s = 6.0, r.escape_speed_mps = 0.9;
  r.mode_at_contact = "AVOID";
  const auto cause = [](const EncounterRecord& x) {
    const CauseFinding f = Attribute(x, 1.5);
    return std::string(ToString(f.cause)) + (f.detail.empty() ? "" : "/" + std::string(f.detail));
  };
  EXPECT_EQ(cause(r), "avoider");
  EncounterRecord x = r;
  x.mode_at_contact = "COAST";
  EXPECT_EQ(cause(x), "coast");
  x.mode_at_contact = "PILOT";
  EXPECT_EQ(cause(x), "released");
  x.escape_speed_mps = 1.6;
  EXPECT_EQ(cause(x), "unescapable_at_alert") << "before the mode";
  x.escape_speed_mps = kInf;
  EXPECT_EQ(cause(x), "unescapable_at_alert") << "inside already at the alert";
  x.first_threat_s = 10.0;
  EXPECT_EQ(cause(x), "unescapable_at_alert") << "an alert at the contact is before it";
  x.first_threat_s = 10.001;
  EXPECT_EQ(cause(x), "no_alert") << "an alert after the contact is none";
  x.tracked_at_contact = false;
  EXPECT_EQ(cause(x), "track_lost/in_view");
  x.in_view_at_contact = false;
  EXPECT_EQ(cause(x), "track_lost/blind_sector");
  x.first_confirmed_s = 10.2;
  EXPECT_EQ(cause(x), "never_tracked/unconfirmed") << "confirmed only after the contact";
  x.first_return_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(cause(x), "never_tracked/no_returns");
  x.first_in_view_s = 11.0;
  EXPECT_EQ(cause(x), "never_tracked/blind_sector");
  x.first_in_range_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(cause(x), "never_tracked/out_of_range");
  x.first_fallback_s = 9.0;
  EXPECT_EQ(cause(x), "solver/fallback");
  x.first_fallback_s = 10.5;
  EXPECT_EQ(cause(x), "never_tracked/out_of_range") << "a fallback after the contact did not cause it";
  x.outcome = Outcome::kDiverged;
  EXPECT_EQ(cause(x), "solver/diverged");
  // A near miss's contact is its closest approach.
  EncounterRecord near = r;
  near.collision = false, near.first_collision_s = std::numeric_limits<double>::quiet_NaN(), near.min_rd_m = 0.2;
  near.first_threat_s = 10.3;
  EXPECT_EQ(cause(near), "avoider") << "alerted before the closest approach at 10.4 s";
  near.first_threat_s = 10.5;
  EXPECT_EQ(cause(near), "no_alert");
  EXPECT_TRUE(NeedsCause(near, 0.5));
  EXPECT_FALSE(NeedsCause(near, 0.2)) << "0.2 m is not within a 0.2 m margin";
  near.min_rd_m = -0.0;
  EXPECT_TRUE(NeedsCause(near, 0.5));
}

// In a campaign every record that counts as a collision or is a near miss has a cause, and no
// other record has one.
TEST(Cause, EveryCountedCollisionAndNearMissOfACampaignHasACause) {
  sampler::CampaignConfig c = sampler::DefaultCampaign();
  c.encounters = 40;
  c.avoiders = {"none", "guidance", "vo"};
  c.inject_divergence = {5};
  int causes = 0;
  for (std::uint64_t k = 0; k < c.encounters; ++k) {
    for (int a = 0; a < static_cast<int>(c.avoiders.size()); ++a) {
      engine::Config e = sampler::SampleEncounter(c, k);
      e.avoider.name = c.avoiders[static_cast<std::size_t>(a)];
      const std::optional<EncounterRecord> r = RunEncounter(e, k, a, nullptr, c.near_miss_m);
      ASSERT_TRUE(r);
      EXPECT_EQ(!r->cause.empty(), NeedsCause(*r, c.near_miss_m)) << k << " " << a;
      EXPECT_EQ(r->cause_detail.empty(), r->cause != "solver" && r->cause != "never_tracked" && r->cause != "track_lost");
      causes += !r->cause.empty();
      if (k == 5) {
        EXPECT_EQ(r->cause, "solver");
      }
    }
  }
  EXPECT_GT(causes, 20);
}

}  // namespace
}  // namespace saa::runner
