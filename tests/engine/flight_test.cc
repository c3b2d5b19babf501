// Closed-loop flights of the whole vehicle stack: hover, steps, turns, reversals, convergence.

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

#include "engine/angles.h"
#include "engine/simulation.h"
#include "engine/world.h"
#include "testing/flight.h"

namespace saa::engine {
namespace {

using namespace state;
using saa::testing::HorizontalSpeed;
using saa::testing::OpenSky;
using saa::testing::Reversal;

TEST(Flight, HoverWithZeroCommandDriftsLessThanAMillimetre) {
  Simulation sim(OpenSky({0, 0}, {0, 0}, 10.0));
  const Eigen::Vector3d start = sim.state().head<3>();
  sim.Run();
  EXPECT_LT((sim.state().head<3>() - start).norm(), 1e-3);
  const double hover = std::sqrt(0.65 * 9.81 / (4 * 3.13e-5));
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(sim.allocation().rotor_speeds_radps[i], hover, 1e-6);
}

struct StepResponse {
  double overshoot_mps = 0, settle_s = 0, max_altitude_error_m = 0;
};

StepResponse FlyStep(AttitudeFrame frame) {
  Config c = OpenSky({0, 0}, {1.5, 0}, 8.0);
  c.control.attitude_frame = frame;
  Simulation sim(c);
  StepResponse r;
  double peak = 0;
  while (!sim.done()) {
    sim.Step();
    const double v = sim.state()[kVx];
    peak = std::max(peak, v);
    if (std::abs(v - 1.5) > 0.02 * 1.5) r.settle_s = sim.time_s();  // last time outside the 2 % band
    r.max_altitude_error_m = std::max(r.max_altitude_error_m, std::abs(sim.state()[kZ] + 2.0));
  }
  r.overshoot_mps = peak - 1.5;
  return r;
}

TEST(Flight, VelocityStepSettlesWithinTwoPercentAndStays) {
  // Measured: no overshoot, settled to 2 % after 0.69 s (the acceleration limit g tan 25° is
  // active for the first 0.2 s, then the −5 rad/s velocity pole dominates).
  for (AttitudeFrame f : {AttitudeFrame::kDesiredYaw, AttitudeFrame::kActualYaw}) {
    const StepResponse r = FlyStep(f);
    EXPECT_LT(r.overshoot_mps, 0.01 * 1.5);
    EXPECT_GT(r.settle_s, 0.4);  // a physical vehicle needs time: catches a controller that cheats
    EXPECT_LT(r.settle_s, 1.0);
    EXPECT_LT(r.max_altitude_error_m, 0.05);  // measured 0.028 m
  }
}

TEST(Flight, YawTurnsTheShortWayAcrossPlusMinusPi) {
  // Facing 170°, commanded towards −170°: the yaw goes up through 180°, never back down through 0.
  const double h = DegToRad(-170);
  Simulation sim(OpenSky({0, 0}, {1.5 * std::cos(h), 1.5 * std::sin(h)}, 5.0, 170.0));
  double lo = 1e9, hi = -1e9;
  while (!sim.done()) {
    sim.Step();
    lo = std::min(lo, sim.state()[kYaw]);
    hi = std::max(hi, sim.state()[kYaw]);
  }
  EXPECT_GT(lo, DegToRad(169.9));
  EXPECT_LT(hi, DegToRad(191.0));
  EXPECT_NEAR(WrapAngle(sim.state()[kYaw] - h), 0.0, DegToRad(0.1));
  EXPECT_NEAR(HorizontalSpeed(sim.state()), 1.5, 0.01);
}

struct ReversalStats {
  double peak_speed_mps = 0, max_tilt_rad = 0, max_altitude_error_m = 0;
  double min_commanded_thrust_n = 1e9, max_commanded_thrust_n = 0, max_applied_thrust_n = 0;
  bool thrust_moved_without_mixer_saturation = false;
  Divergence divergence = Divergence::kNone;
  StateVector final_state;
};

ReversalStats FlyReversal(AttitudeFrame frame) {
  Simulation sim(Reversal(frame));
  ReversalStats r;
  while (!sim.done()) {
    sim.Step();
    const StateVector& x = sim.state();
    if (sim.time_s() <= 2.0) continue;
    r.peak_speed_mps = std::max(r.peak_speed_mps, HorizontalSpeed(x));
    r.max_tilt_rad = std::max({r.max_tilt_rad, std::abs(x[kRoll]), std::abs(x[kPitch])});
    r.max_altitude_error_m = std::max(r.max_altitude_error_m, std::abs(x[kZ] + 2.0));
    r.min_commanded_thrust_n = std::min(r.min_commanded_thrust_n, sim.setpoint().thrust_n);
    r.max_commanded_thrust_n = std::max(r.max_commanded_thrust_n, sim.setpoint().thrust_n);
    const Allocation& a = sim.allocation();
    r.max_applied_thrust_n = std::max(r.max_applied_thrust_n, a.applied[0]);
    if (std::abs(a.applied[0] - sim.setpoint().thrust_n) > 1e-9 && !a.thrust_clipped) {
      r.thrust_moved_without_mixer_saturation = true;
    }
  }
  r.divergence = sim.metrics().divergence;
  r.final_state = sim.state();
  return r;
}

TEST(Flight, ReversalInBothFramesStaysWithinLimits) {
  // Measured (1 ms, defaults): desired_yaw peaks at 3.23 m/s, max altitude error 0.096 m;
  // actual_yaw peaks at 1.501 m/s, 0.041 m. Tilt stays at the 25° limit plus the attitude
  // loop's tracking error. While roll/pitch saturate the rotors the mixer moves the collective
  // (up to 2.0 m g applied); the commanded thrust stays in [0.5, 1.6] m g.
  const double weight = 0.65 * 9.81;
  for (AttitudeFrame f : {AttitudeFrame::kDesiredYaw, AttitudeFrame::kActualYaw}) {
    SCOPED_TRACE(std::string(ToString(f)));
    const ReversalStats r = FlyReversal(f);
    EXPECT_EQ(r.divergence, Divergence::kNone);
    EXPECT_LT(r.max_tilt_rad, DegToRad(27.0));
    EXPECT_GE(r.min_commanded_thrust_n, 0.5 * weight - 1e-9);
    EXPECT_LE(r.max_commanded_thrust_n, 1.6 * weight + 1e-9);
    EXPECT_LE(r.max_applied_thrust_n, 2.05 * weight);
    EXPECT_FALSE(r.thrust_moved_without_mixer_saturation);
    EXPECT_LT(r.max_altitude_error_m, 0.15);
    EXPECT_LT(r.peak_speed_mps, 3.5);
    // 8 s after the reversal the vehicle flies south at 1.5 m/s, facing south.
    EXPECT_NEAR(r.final_state[kVx], -1.5, 0.01);
    EXPECT_NEAR(r.final_state[kVy], 0.0, 0.01);
    EXPECT_NEAR(std::abs(WrapAngle(r.final_state[kYaw])), M_PI, DegToRad(0.5));
  }
}

TEST(Flight, PaperFrameOvershootsInTheTurnAndActualYawBarelyDoes) {
  // docs/model.md, "Controller": with α, β from the desired yaw the tilt is applied in the wrong direction while the
  // real yaw lags, and the vehicle speeds up before it turns.
  EXPECT_GT(FlyReversal(AttitudeFrame::kDesiredYaw).peak_speed_mps, 2.5);
  EXPECT_LT(FlyReversal(AttitudeFrame::kActualYaw).peak_speed_mps, 1.55);
}

TEST(Flight, AltitudeHeldDuringHorizontalManoeuvres) {
  // A zig-zag of 90° turns at 1.5 m/s: altitude within 0.1 m of 2 m throughout.
  Config c = OpenSky({0, 0}, {0, 0}, 12.0);
  c.scenario.pilot.model = PilotModel::kSchedule;
  c.scenario.pilot.steps = {{0, {1.5, 0}}, {3, {0, 1.5}}, {6, {-1.5, 0}}, {9, {0, -1.5}}};
  Simulation sim(c);
  sim.Run();
  EXPECT_EQ(sim.metrics().divergence, Divergence::kNone);
  EXPECT_LT(sim.metrics().max_altitude_error_m, 0.1);
}

StateVector FlyWithStep(double dt_s) {
  // The loops run at fixed rates (250 Hz attitude, 50 Hz velocity) so that every dt updates the
  // controller at the same instants: what remains between runs is the integration error.
  Config c = OpenSky({0, 0}, {-1.2, 0.9}, 2.0);
  c.sim.dt_s = dt_s;
  c.control.attitude_rate_hz = 250;
  c.control.velocity_rate_hz = 50;
  Simulation sim(c);
  sim.Run();
  return sim.state();
}

TEST(Flight, ThePilotsOwnFlightDeviatesFromItsIntendedPathByNothing) {
  Simulation sim(OpenSky({1.5, 0.0}, {1.5, 0.0}, 10.0));
  sim.Run();
  EXPECT_LT(sim.metrics().avoidance.max_path_deviation_m, 1e-3);
}

// The deviation is the cross-track distance to the intended track (a polyline through the
// schedule's turns), read at the velocity loop: checked against every step's distance,
// brute force. A right-angle turn is cut inside the corner; a reversal overshoots the turn
// point (and swings out sideways as it turns).
TEST(Flight, PathDeviationIsTheLargestDistanceFromTheIntendedTrack) {
  for (const Eigen::Vector2d& second : {Eigen::Vector2d(0.0, 1.5), Eigen::Vector2d(-1.5, 0.0)}) {
    Config c = OpenSky({1.5, 0.0}, {1.5, 0.0}, 8.0);
    c.scenario.pilot.model = PilotModel::kSchedule;
    c.scenario.pilot.steps = {{0.0, {1.5, 0.0}}, {2.0, second}};
    const std::vector<Eigen::Vector2d> track = {{0.0, 0.0}, {3.0, 0.0}, Eigen::Vector2d(3.0, 0.0) + 6.0 * second};
    const auto distance = [&](const Eigen::Vector2d& p) {
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t i = 1; i < track.size(); ++i) {
        const Eigen::Vector2d a = track[i - 1], ab = track[i] - a;
        const double f = std::clamp((p - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
        best = std::min(best, (p - a - f * ab).norm());
      }
      return best;
    };
    Simulation sim(c);
    double brute = 0.0, furthest_x = 0.0;
    while (!sim.done()) {
      sim.Step();
      brute = std::max(brute, distance({sim.state()[kX], sim.state()[kY]}));
      furthest_x = std::max(furthest_x, sim.state()[kX]);
    }
    const double d = sim.metrics().avoidance.max_path_deviation_m;
    EXPECT_GT(d, 0.05) << "the turn is not followed exactly";
    EXPECT_LE(d, brute + 1e-12);
    EXPECT_GT(d, brute - 2e-3) << "read at the velocity loop, within its period's travel";
    EXPECT_GE(d, furthest_x - 3.0 - 2e-3) << "past the turn point is off the track";
  }
}

TEST(Flight, Rk4ClosedLoopErrorFallsSixteenfoldPerHalving) {
  // Measured: 3.5e-9, 2.2e-10, 1.4e-11 at 4, 2, 1 ms (ratios 16.0, 15.4).
  const StateVector ref = FlyWithStep(0.125e-3);
  const double e4 = (FlyWithStep(4e-3) - ref).norm();
  const double e2 = (FlyWithStep(2e-3) - ref).norm();
  const double e1 = (FlyWithStep(1e-3) - ref).norm();
  EXPECT_NEAR(e4 / e2, 16.0, 3.0);
  EXPECT_NEAR(e2 / e1, 16.0, 3.0);
  EXPECT_LT(e1, 1e-9);
}

TEST(Flight, PaperScenarioWithoutAvoidanceCollidesWithObjectOneAtSevenAndAHalfSeconds) {
  // Straight flight at 1 m/s: object 1's relative track (30 − 4t, t − 10) meets the 2.5 m
  // collision radius at t = 255/34 = 7.5 s; the closest approach is at t = 130/17 s, R_d ≈ −0.075 m.
  Simulation sim(Config{});
  sim.Run();
  const RunMetrics& m = sim.metrics();
  ASSERT_EQ(m.objects.size(), 2u);
  EXPECT_TRUE(m.objects[0].collided());
  EXPECT_NEAR(m.objects[0].first_collision_s, 7.5, 0.01);
  EXPECT_NEAR(m.objects[0].t_min_rd_s, 130.0 / 17.0, 0.01);
  const double dx = 30 - 4 * 130.0 / 17.0, dy = 130.0 / 17.0 - 10;
  EXPECT_NEAR(m.objects[0].min_rd_m, std::hypot(dx, dy) - 2.5, 1e-3);
  EXPECT_FALSE(m.objects[1].collided());
  EXPECT_TRUE(m.collision());
  EXPECT_NEAR(m.first_collision_s(), 7.5, 0.01);
}

TEST(Flight, TheTruthAtEveryStepIsEachObjectsClosedFormState) {
  // Observe() writes only a straight object's centre, its velocity and radius once at
  // construction: at every step each object's whole state (centre, velocity, radius) must be
  // the closed form's at that time, bit for bit, for straight, turning and accelerating paths.
  Config c;
  c.scenario.objects.push_back({{12.0, 6.0}, {-0.5, -0.8}, 0.7, 25.0, 0.0});
  c.scenario.objects.push_back({{18.0, -3.0}, {-0.6, 0.0}, 1.2, 0.0, 0.05});
  c.scenario.objects.push_back({{-6.0, 9.0}, {0.0, 0.0}, 0.4, 0.0, 0.0});
  Simulation sim(c);
  const auto check = [&] {
    for (std::size_t i = 0; i < c.scenario.objects.size(); ++i) {
      const ObjectState truth = ObjectAt(c.scenario.objects[i], sim.time_s()), &o = sim.objects()[i];
      ASSERT_EQ(o.center_m, truth.center_m) << "object " << i << " at " << sim.time_s();
      ASSERT_EQ(o.velocity_mps, truth.velocity_mps) << "object " << i << " at " << sim.time_s();
      ASSERT_EQ(o.radius_m, truth.radius_m) << "object " << i << " at " << sim.time_s();
    }
  };
  check();
  while (!sim.done()) {
    sim.Step();
    check();
    if (::testing::Test::HasFatalFailure()) return;
  }
}

TEST(Flight, SeparationAndSpeedExtremaAreThoseOfEveryStepEvaluated) {
  // Observe() takes a square root only when a square beats its best so far. Brute force: R_d and
  // the speed at every step, by their defining formulas, give the same minima, maxima and times,
  // bit for bit. The paper scenario (a collision, avoidance modes) plus a turning and an
  // accelerating object.
  Config c;
  c.scenario.objects.push_back({{12.0, 6.0}, {-0.5, -0.8}, 0.7, 25.0, 0.0});
  c.scenario.objects.push_back({{18.0, -3.0}, {-0.6, 0.0}, 1.2, 0.0, 0.05});
  Simulation sim(c);
  const std::size_t n = c.scenario.objects.size();
  std::vector<double> min_rd(n, std::numeric_limits<double>::infinity()), t_min(n, 0.0), t_hit(n, std::nan(""));
  double max_speed = 0.0, t_max_speed = 0.0, max_in_avoid = 0.0;
  const auto observe = [&] {
    const StateVector& x = sim.state();
    for (std::size_t i = 0; i < n; ++i) {
      const ObjectState& o = sim.objects()[i];
      const double rd = (Eigen::Vector2d(x[kX], x[kY]) - o.center_m).norm() - c.zones.gamma4_m - o.radius_m;
      if (rd < min_rd[i]) min_rd[i] = rd, t_min[i] = sim.time_s();
      if (rd < 0.0 && std::isnan(t_hit[i])) t_hit[i] = sim.time_s();
      EXPECT_EQ(sim.rd_m(i), rd);
    }
    const double speed = std::sqrt(x[kVx] * x[kVx] + x[kVy] * x[kVy]);
    if (speed > max_speed) max_speed = speed, t_max_speed = sim.time_s();
    if (sim.step_index() > 0 && sim.mode() == Mode::kAvoid) max_in_avoid = std::max(max_in_avoid, speed);
  };
  observe();
  while (!sim.done()) sim.Step(), observe();
  const RunMetrics& m = sim.metrics();
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_EQ(m.objects[i].min_rd_m, min_rd[i]) << "object " << i;
    EXPECT_EQ(m.objects[i].t_min_rd_s, t_min[i]) << "object " << i;
    EXPECT_EQ(std::isnan(m.objects[i].first_collision_s), std::isnan(t_hit[i])) << "object " << i;
    if (!std::isnan(t_hit[i])) {
      EXPECT_EQ(m.objects[i].first_collision_s, t_hit[i]) << "object " << i;
    }
  }
  EXPECT_EQ(m.min_rd_m, *std::min_element(min_rd.begin(), min_rd.end()));
  EXPECT_EQ(m.max_speed_mps, max_speed);
  EXPECT_EQ(m.t_max_speed_s, t_max_speed);
  EXPECT_EQ(m.avoidance.max_speed_in_avoid_mps, max_in_avoid);
  EXPECT_TRUE(m.collision());  // the brute force above saw a collision to compare
  EXPECT_GT(max_in_avoid, 0.0);  // and avoidance
}

TEST(Flight, DivergenceIsAnOutcomeNotACrash) {
  // A wildly mistuned attitude loop (positive feedback through w < 0 is not accepted by the
  // config, so flip the sign by hand) tumbles: the run ends early and says why.
  Config c = OpenSky({0, 0}, {1.5, 0}, 10.0);
  c.control.w_pitch = -c.control.w_pitch;
  Simulation sim(c);
  sim.Run();
  EXPECT_EQ(sim.metrics().divergence, Divergence::kAttitudeLimit);
  EXPECT_LT(sim.metrics().end_time_s, 10.0);
}

}  // namespace
}  // namespace saa::engine
