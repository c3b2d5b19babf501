#include "avoiders/conformance.h"

#include <cmath>
#include <cstring>
#include <exception>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "avoiders/avoider.h"
#include "engine/lidar.h"
#include "engine/rng.h"
#include "engine/simulation.h"

namespace saa::avoiders {
namespace {

// A scene: the threats, the same objects as confirmed tracks and as a LIDAR scan, so that an
// avoider sees them whichever input it reads (threats, tracks or range returns).
struct Scene {
  std::string label;
  std::vector<engine::Threat> threats;
  std::vector<engine::Track> tracks;
  engine::LidarScan scan;
  bool with_tracks = true;  // false: threats alone, no tracks and no scan
  Eigen::Vector2d uav_position{0.0, 0.0};
  Eigen::Vector2d uav_velocity{1.0, 0.2};
  Eigen::Vector2d pilot_velocity{1.2, 0.3};
  double r_max = 1.5;
};

engine::Threat ThreatAt(const Eigen::Vector2d& uav_p, const Eigen::Vector2d& uav_v, const Eigen::Vector2d& p,
                        const Eigen::Vector2d& v, double radius, int id) {
  engine::Threat t;
  t.position_m = p;
  t.velocity_mps = v;
  t.radius_m = radius;
  t.track_id = id;
  t.engagement = engine::Engage(uav_p, uav_v, p, v, radius, engine::ZonesConfig{}, engine::TtcModel::kPaper);
  return t;
}

void Perceive(Scene& s) {
  std::vector<engine::ObjectState> objects;
  for (const engine::Threat& t : s.threats) {
    engine::Track tr;
    tr.id = t.track_id;
    tr.position_m = t.position_m;
    tr.velocity_mps = t.velocity_mps;
    tr.radius_m = t.radius_m;
    tr.confirmed = true;
    s.tracks.push_back(tr);
    objects.push_back({t.position_m, t.velocity_mps, t.radius_m});
  }
  const engine::Lidar lidar{engine::LidarConfig{}};
  s.scan = lidar.MakeScan();
  engine::StateVector x = engine::StateVector::Zero();
  x[engine::state::kX] = s.uav_position.x();
  x[engine::state::kY] = s.uav_position.y();
  x[engine::state::kZ] = -2.0;
  x[engine::state::kVx] = s.uav_velocity.x();
  x[engine::state::kVy] = s.uav_velocity.y();
  x[engine::state::kYaw] = std::atan2(s.uav_velocity.y(), s.uav_velocity.x());
  lidar.Scan(x, objects, 0, nullptr, s.scan);
}

// n threats around the UAV at 2.5–20 m, moving at up to 4 m/s: set k, from a fixed stream.
Scene RandomScene(int n, std::uint64_t k) {
  const engine::CounterRng rng(21, k, engine::Stream::kGeometry);
  std::uint64_t j = 0;
  auto u = [&](double lo, double hi) { return lo + (hi - lo) * engine::UniformOpen01(rng.Words(0, j++)[0]); };
  Scene s;
  s.label = std::to_string(n) + " threat(s), set " + std::to_string(k);
  for (int i = 0; i < n; ++i) {
    const double bearing = u(-3.14, 3.14), range = u(2.5, 20);
    const Eigen::Vector2d p = range * Eigen::Vector2d(std::cos(bearing), std::sin(bearing));
    const double speed = u(0, 4), heading = u(-3.14, 3.14);
    const Eigen::Vector2d v = speed * Eigen::Vector2d(std::cos(heading), std::sin(heading));
    s.threats.push_back(ThreatAt(s.uav_position, s.uav_velocity, p, v, u(0.2, 2), i + 1));
  }
  Perceive(s);
  return s;
}

// Geometry an evaluation can hand over, if rarely: an object inside the UAV's radius or
// exactly at its centre, objects on top of each other, no relative motion, a UAV at rest, a
// far or fast object, threats without tracks, a tiny r_max, a pilot far above r_max.
std::vector<Scene> DegenerateScenes() {
  std::vector<Scene> out;
  auto add = [&](std::string label, std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> objects, double radius,
                 auto&& tweak) {
    Scene s;
    s.label = std::move(label);
    tweak(s);
    int id = 1;
    for (const auto& [p, v] : objects) s.threats.push_back(ThreatAt(s.uav_position, s.uav_velocity, s.uav_position + p, v, radius, id++));
    if (s.with_tracks) Perceive(s);
    out.push_back(std::move(s));
  };
  auto none = [](Scene&) {};
  const Eigen::Vector2d zero(0.0, 0.0), ahead(4.0, 0.0), closing(-1.5, 0.0);
  add("an object at the UAV's centre, at rest", {{zero, zero}}, 0.5, none);
  add("an object at the UAV's centre, moving", {{zero, closing}}, 0.5, none);
  add("an object overlapping the UAV (R_d < 0)", {{{1.0, 0.0}, closing}}, 1.0, none);
  add("two objects on top of each other", {{ahead, closing}, {ahead, closing}}, 0.5, none);
  add("ten identical objects", std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>(10, {ahead, closing}), 0.5, none);
  add("an object of zero radius", {{ahead, closing}}, 0.0, none);
  add("an object moving with the UAV (no relative motion)", {{ahead, {1.0, 0.2}}}, 0.5, none);
  add("UAV and pilot at rest", {{ahead, closing}}, 0.5, [](Scene& s) {
    s.uav_velocity = {0.0, 0.0};
    s.pilot_velocity = {0.0, 0.0};
  });
  add("an object 10 km away", {{{1e4, 0.0}, closing}}, 0.5, none);
  add("an object closing at 50 m/s", {{{30.0, 0.0}, {-50.0, 0.0}}}, 0.5, none);
  add("threats with no tracks and no scan", {{ahead, closing}}, 0.5, [](Scene& s) { s.with_tracks = false; });
  add("r_max of 1 cm/s", {{ahead, closing}}, 0.5, [](Scene& s) { s.r_max = 0.01; });
  add("a pilot commanding 10 m/s", {{ahead, closing}}, 0.5, [](Scene& s) { s.pilot_velocity = {10.0, 0.0}; });
  add("the UAV 100 km from the origin", {{ahead, closing}}, 0.5, [](Scene& s) { s.uav_position = {1e5, -1e5}; });
  return out;
}

AvoiderInput InputOf(const Scene& s) {
  AvoiderInput in;
  if (s.with_tracks) in.tracks = s.tracks, in.scan = &s.scan;
  in.uav_position_m = s.uav_position;
  in.uav_velocity_mps = s.uav_velocity;
  in.uav_yaw_rad = std::atan2(s.uav_velocity.y(), s.uav_velocity.x());
  in.yaw_at_onset_rad = in.uav_yaw_rad - 0.1;
  in.altitude_m = 2.0;
  in.pilot_velocity_mps = s.pilot_velocity;
  in.r_max_mps = s.r_max;
  in.threats = s.threats;
  return in;
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool SameOutput(const AvoiderOutput& a, const AvoiderOutput& b) {
  return SameBits(a.velocity_mps.x(), b.velocity_mps.x()) && SameBits(a.velocity_mps.y(), b.velocity_mps.y()) &&
         SameBits(a.altitude_m, b.altitude_m) && a.status == b.status;
}

std::string Vec(const Eigen::Vector2d& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.6g, %.6g)", v.x(), v.y());
  return buf;
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

// Every call goes through here: an exception is recorded (against no_exceptions) and the call
// counts as not returned.
class Calls {
 public:
  std::optional<AvoiderOutput> Command(Avoider& a, const AvoiderInput& in, const std::string& where) {
    try {
      return a.Command(in);
    } catch (const std::exception& e) {
      Record(where, "Command()", e.what());
    } catch (...) {
      Record(where, "Command()", "an exception that is not a std::exception");
    }
    return std::nullopt;
  }
  bool Reset(Avoider& a, const std::string& where) {
    try {
      a.Reset();
      return true;
    } catch (const std::exception& e) {
      Record(where, "Reset()", e.what());
    } catch (...) {
      Record(where, "Reset()", "an exception that is not a std::exception");
    }
    return false;
  }
  std::optional<std::int64_t> MaxStatusCount(const Avoider& a, const std::string& where) {
    try {
      std::int64_t m = 0;
      for (const engine::SolverStatusCount& s : a.solver_statuses()) m = std::max(m, s.count);
      return m;
    } catch (const std::exception& e) {
      Record(where, "solver_statuses()", e.what());
    } catch (...) {
      Record(where, "solver_statuses()", "an exception that is not a std::exception");
    }
    return std::nullopt;
  }
  void Record(const std::string& where, const std::string& call, const std::string& what) {
    if (first_.empty()) first_ = call + " threw on " + where + ": " + what;
    ++count_;
  }
  int count() const { return count_; }
  const std::string& first() const { return first_; }

 private:
  int count_ = 0;
  std::string first_;
};

// Catches what Command() throws during a flight (recorded; the flight is then judged failed)
// and answers with the pilot's command, so the simulation ends normally.
class Guarded final : public Avoider {
 public:
  Guarded(Avoider& inner, Calls& calls, std::string where) : inner_(inner), calls_(calls), where_(std::move(where)) {}
  std::string_view name() const override { return inner_.name(); }
  void Reset() override { calls_.Reset(inner_, where_); }
  AvoiderOutput Command(const AvoiderInput& in) override {
    if (std::optional<AvoiderOutput> out = calls_.Command(inner_, in, where_ + " at t = " + Num(in.t_s) + " s")) return *out;
    if (threw_at_ < 0) threw_at_ = in.t_s;
    AvoiderOutput fallback;
    fallback.velocity_mps = in.pilot_velocity_mps;
    fallback.status = engine::SolveStatus::kFallback;
    return fallback;
  }
  std::span<const engine::SolverStatusCount> solver_statuses() const override { return inner_.solver_statuses(); }
  double threw_at() const { return threw_at_; }

 private:
  Avoider& inner_;
  Calls& calls_;
  std::string where_;
  double threw_at_ = -1.0;
};

PropertyVerdict Verdict(std::string property, std::string claim, bool pass, std::string detail) {
  return {std::move(property), std::move(claim), pass, std::move(detail)};
}

// One flight of `scenario` with the avoider: "" when it is missed by more than 0.1 m, else why not.
std::string Fly(const std::string& name, const engine::Config& settings, engine::Config scenario, Calls& calls,
                const std::string& label) {
  scenario.avoider = settings.avoider;
  scenario.avoider.name = name;
  {
    engine::Simulation alone(scenario, nullptr);
    alone.Run();
    if (!alone.metrics().collision()) return label + ": the pilot alone does not collide here (the scenario is broken)";
  }
  const std::unique_ptr<Avoider> a = MakeAvoider(name, settings, "config");
  Guarded guarded(*a, calls, label);
  engine::Simulation sim(scenario, &guarded);
  sim.Run();
  const engine::RunMetrics& m = sim.metrics();
  if (guarded.threw_at() >= 0) return label + ": an exception escaped Command() at t = " + Num(guarded.threw_at()) + " s";
  if (m.divergence != engine::Divergence::kNone) {
    return label + ": the flight diverged (" + std::string(engine::ToString(m.divergence)) + " at t = " + Num(m.end_time_s) + " s)";
  }
  if (m.collision()) return label + ": collided at t = " + Num(m.first_collision_s()) + " s (min R_d " + Num(m.min_rd_m) + " m)";
  if (m.min_rd_m <= 0.1) return label + ": missed by only " + Num(m.min_rd_m) + " m";
  return "";
}

}  // namespace

bool Conformance::passed() const {
  for (const PropertyVerdict& p : properties) {
    if (!p.pass) return false;
  }
  return true;
}

engine::Config HeadOnScenario(double offset_m) {
  engine::Config c;
  c.perception.mode = engine::PerceptionMode::kGroundTruth;
  c.evaluation.rate_hz = 40.0;
  c.scenario.duration_s = 25.0;
  c.scenario.objects = {{{25.0, offset_m}, {-1.5, 0.0}, 0.5}};
  return c;
}

engine::Config PaperScenario() {
  engine::Config c;  // the default config is the paper's Section VI scenario
  c.perception.mode = engine::PerceptionMode::kGroundTruth;
  c.evaluation.rate_hz = 40.0;
  return c;
}

Conformance CheckAvoider(const std::string& name, const engine::Config& config) {
  ValidateAvoiderConfig([&] {
    engine::Config c = config;
    c.avoider.name = name;
    return c;
  }(), "config");
  Conformance out;
  out.avoider = name;
  Calls calls;
  auto make = [&] { return MakeAvoider(name, config, "config"); };

  // name
  {
    const std::unique_ptr<Avoider> a = make();
    const std::string got(a->name());
    out.properties.push_back(Verdict("name", "name() returns the registered name", got == name,
                                     got == name ? "\"" + got + "\"" : "returns \"" + got + "\", registered as \"" + name + "\""));
  }
  // defaults
  {
    const AvoiderRegistration* r = FindAvoider(name);
    std::string why;
    try {
      CheckAvoiderRegistration([&] {
        AvoiderRegistration copy = *r;
        copy.name = "conformance_probe";  // the check refuses a taken name
        return copy;
      }());
    } catch (const std::exception& e) {
      why = e.what();
    }
    out.properties.push_back(Verdict("defaults", "builds from its defaults, which read back unchanged", why.empty(),
                                     why.empty() ? "ok" : why));
  }

  // bounded, deterministic, reacts: 200 random scenes at three r_max, two instances side by side.
  std::vector<Scene> scenes;
  for (int n = 1; n <= 10; ++n) {
    for (std::uint64_t k = 0; k < 20; ++k) scenes.push_back(RandomScene(n, k));
  }
  const std::vector<Scene> degenerate = DegenerateScenes();
  std::string unbounded, nondeterministic;
  int reacted = 0, judged = 0;
  {
    const std::unique_ptr<Avoider> a = make(), b = make();
    auto judge = [&](const Scene& s, const std::string& where) {
      const AvoiderInput in = InputOf(s);
      const std::optional<AvoiderOutput> oa = calls.Command(*a, in, where);
      const std::optional<AvoiderOutput> ob = calls.Command(*b, in, where);
      if (!oa) return;
      ++judged;
      const double speed = oa->velocity_mps.norm();
      const bool finite = oa->velocity_mps.allFinite() && (std::isnan(oa->altitude_m) || std::isfinite(oa->altitude_m));
      if (unbounded.empty() && (!finite || !(speed <= s.r_max * (1 + 1e-9)))) {
        unbounded = where + ": command " + Vec(oa->velocity_mps) + (finite ? ", speed " + Num(speed) + " m/s > r_max " + Num(s.r_max) : "") +
                    (std::isfinite(oa->altitude_m) || std::isnan(oa->altitude_m) ? "" : ", altitude " + Num(oa->altitude_m));
      }
      if (ob && nondeterministic.empty() && !SameOutput(*oa, *ob)) {
        nondeterministic = where + ": " + Vec(oa->velocity_mps) + " and " + Vec(ob->velocity_mps) + " from the same input";
      }
    };
    for (const double r_max : {1.5, 0.8, 3.0}) {
      for (Scene s : scenes) {
        s.r_max = r_max;
        judge(s, s.label + ", r_max " + Num(r_max) + " m/s");
      }
    }
    for (const Scene& s : degenerate) judge(s, s.label);
  }
  // reacts: a fresh instance on the r_max = 1.5 scenes.
  {
    const std::unique_ptr<Avoider> a = make();
    for (const Scene& s : scenes) {
      const std::optional<AvoiderOutput> o = calls.Command(*a, InputOf(s), s.label);
      if (o && o->velocity_mps != s.pilot_velocity) ++reacted;
    }
  }
  out.properties.push_back(Verdict("bounded",
                                   "every command finite and within r_max: 1–10 threats in 200 scenes at r_max 0.8, 1.5 and 3 m/s, "
                                   "and " + std::to_string(degenerate.size()) + " degenerate scenes",
                                   unbounded.empty(), unbounded.empty() ? std::to_string(judged) + " commands" : unbounded));
  out.properties.push_back(Verdict("deterministic", "two instances fed the same inputs give bit-identical outputs",
                                   nondeterministic.empty(), nondeterministic.empty() ? "ok" : nondeterministic));

  // pilot
  {
    const std::unique_ptr<Avoider> a = make();
    Scene s;
    s.label = "no threats and no tracks";
    s.with_tracks = false;
    const std::optional<AvoiderOutput> o = calls.Command(*a, InputOf(s), s.label);
    const bool pass = !o || o->velocity_mps == s.pilot_velocity;
    out.properties.push_back(Verdict("pilot", "with no threats and no tracks, the pilot's command exactly", pass,
                                     pass ? "ok" : "commands " + Vec(o->velocity_mps) + " for the pilot's " + Vec(s.pilot_velocity)));
  }
  out.properties.push_back(Verdict("reacts", "1–10 threats: the command differs from the pilot's in more than 10 of 200 scenes",
                                   reacted > 10, std::to_string(reacted) + " of 200 scenes"));

  // reset: after unrelated inputs and Reset(), each probe gives a fresh instance's command.
  {
    std::string why;
    const std::unique_ptr<Avoider> fresh = make(), used = make();
    for (std::uint64_t probe = 0; probe < 3 && why.empty(); ++probe) {
      const Scene p = RandomScene(3, 7 + probe);
      const std::optional<AvoiderOutput> expected = calls.Command(*fresh, InputOf(p), p.label + " (fresh instance)");
      if (!calls.Reset(*fresh, "a fresh instance")) continue;
      for (std::uint64_t k = 0; k < 5; ++k) {
        const Scene other = RandomScene(2, 100 + k);
        calls.Command(*used, InputOf(other), other.label);
      }
      if (!calls.Reset(*used, "an instance after 5 commands")) continue;
      const std::optional<std::int64_t> counts = calls.MaxStatusCount(*used, "after Reset()");
      const std::optional<AvoiderOutput> got = calls.Command(*used, InputOf(p), p.label + " (after Reset())");
      if (!expected || !got) continue;
      if (!SameOutput(*expected, *got)) {
        why = p.label + ": " + Vec(got->velocity_mps) + " after Reset(), " + Vec(expected->velocity_mps) + " from a fresh instance";
      } else if (counts && *counts > 0) {
        why = "solver_statuses() still counts " + std::to_string(*counts) + " solve(s) after Reset()";
      }
      calls.Reset(*fresh, "a fresh instance");
      calls.Reset(*used, "an instance");
    }
    out.properties.push_back(Verdict("reset", "after Reset(), the same input gives a fresh instance's command; solver-status counts restart",
                                     why.empty(), why.empty() ? "3 probes" : why));
  }

  // head_on and paper_scenario: closed-loop flights, each with a fresh instance.
  std::string head_on;
  for (const double offset : {0.0, 0.3, -1.0}) {
    const std::string why = Fly(name, config, HeadOnScenario(offset), calls, "head-on, offset " + Num(offset) + " m");
    if (head_on.empty()) head_on = why;
  }
  const std::string paper = Fly(name, config, PaperScenario(), calls, "the paper's scenario");

  out.properties.push_back(Verdict("no_exceptions", "no exception escapes Command(), Reset() or solver_statuses()", calls.count() == 0,
                                   calls.count() == 0 ? "ok" : std::to_string(calls.count()) + " exception(s); first: " + calls.first()));
  out.properties.push_back(Verdict("head_on", "the head-on encounters (offsets 0, 0.3, −1 m) are missed by more than 0.1 m",
                                   head_on.empty(), head_on.empty() ? "3 flights" : head_on));
  out.properties.push_back(Verdict("paper_scenario", "the paper's Section VI scenario is missed by more than 0.1 m", paper.empty(),
                                   paper.empty() ? "1 flight" : paper));
  return out;
}

}  // namespace saa::avoiders
