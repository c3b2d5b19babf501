#include "avoiders/conformance.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "avoiders/avoider.h"
#include "avoiders/conformance_cases.h"
#include "engine/rng.h"
#include "engine/simulation.h"

namespace saa::avoiders {
namespace {

using conformance::CaseInput;
using conformance::Lists;
using conformance::Materialized;

// A number as it prints back exactly.
std::string Exact(double v) {
  char buf[40];
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, v);
    if (std::strtod(buf, nullptr) == v || std::isnan(v)) break;
  }
  return buf;
}

std::string Vec(const Eigen::Vector2d& v) { return "(" + Exact(v.x()) + ", " + Exact(v.y()) + ")"; }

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
  PropertyVerdict v;
  v.property = std::move(property);
  v.claim = std::move(claim);
  v.pass = pass;
  v.detail = std::move(detail);
  return v;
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

// What a command breaks of `bounded` on input x: "" when it is finite and within r_max, or when
// the property does not apply (no threat, and the pilot itself beyond r_max: the pilot's
// command may then be passed on).
std::string Unbounded(const CaseInput& x, const AvoiderOutput& o) {
  if (x.threats() == 0 && !(x.pilot_velocity_mps.norm() <= x.r_max_mps)) return "";
  const bool altitude_ok = std::isnan(o.altitude_m) || std::isfinite(o.altitude_m);
  const double speed = o.velocity_mps.norm();
  if (o.velocity_mps.allFinite() && altitude_ok && speed <= x.r_max_mps * (1 + 1e-9)) return "";
  std::string why = "command " + Vec(o.velocity_mps);
  if (!o.velocity_mps.allFinite()) {
    why += ", not finite";
  } else if (!(speed <= x.r_max_mps * (1 + 1e-9))) {
    why += ", speed " + Exact(speed) + " m/s > r_max " + Exact(x.r_max_mps) + " m/s";
  }
  if (!altitude_ok) why += ", altitude " + Exact(o.altitude_m);
  return why;
}

// The inputs `pilot` is judged on: nothing to avoid, no tracks, no scan, and a pilot within
// r_max. (With a scan, a range-based avoider may refuse directions the scan does not cover, as
// velocity_limit does.)
bool PilotDomain(const CaseInput& x) {
  return x.threats() == 0 && x.pilot_velocity_mps.norm() <= x.r_max_mps &&
         std::none_of(x.objects.begin(), x.objects.end(), [](const conformance::CaseObject& o) { return o.tracked; }) && !x.scan;
}

std::string NotPilot(const CaseInput& x, const AvoiderOutput& o) {
  if (!PilotDomain(x) || o.velocity_mps == x.pilot_velocity_mps) return "";
  return "commands " + Vec(o.velocity_mps) + " for the pilot's " + Vec(x.pilot_velocity_mps);
}

// " (where it came from)", or nothing for a case without a label (a shrunk one).
std::string Labelled(const CaseInput& x) { return x.label.empty() ? "" : " (" + x.label + ")"; }

std::string Where(std::size_t call, const CaseInput& x) { return "call " + std::to_string(call) + Labelled(x); }

// The first failure of a property in the main run: the reason, and the calls the instance had
// been fed since it was made (or last reset) up to the failing one.
struct Found {
  std::string reason;
  std::vector<CaseInput> history;
  bool found() const { return !reason.empty(); }
};

// The main run's bookkeeping: every call's exceptions, and what bounded, pilot and reacts see.
struct Observer {
  Calls calls;
  Found bounded, pilot, thrown;
  int bounded_cases = 0, pilot_cases = 0, calls_made = 0;
  std::set<int> bounded_sequences;
  int sequence = -1;  // the sequence being fed (-1: single inputs)
};

// One instance of the avoider and what it has been fed since it was made or reset.
struct Instance {
  std::unique_ptr<Avoider> avoider;
  std::vector<CaseInput> fed;  ///< the last calls, at most 2 kHistory of them
  std::size_t calls = 0;       ///< calls since made or reset
  std::string thrown;          ///< what the last call threw ("" when it returned)
};

// Calls an instance remembers for a counterexample that needs its history (between kHistory and
// twice that many): enough for any state a sequence builds, without keeping a long check's all.
constexpr std::size_t kHistory = 500;

class Checker {
 public:
  Checker(std::string name, const engine::Config& config) : name_(std::move(name)), config_(config) {}

  Instance Make() const {
    Instance in;
    in.avoider = MakeAvoider(name_, config_, "config");
    return in;
  }

  // One call, from storage `padding` entries in; judged for the observer when there is one.
  std::optional<AvoiderOutput> Call(Instance& in, const CaseInput& x, Observer* obs, int padding = 0) const {
    in.fed.push_back(x);
    ++in.calls;
    if (in.fed.size() > 2 * kHistory) in.fed.erase(in.fed.begin(), in.fed.begin() + static_cast<std::ptrdiff_t>(kHistory));
    const Materialized m(x, padding);
    std::optional<AvoiderOutput> out;
    in.thrown.clear();
    try {
      out = in.avoider->Command(m.input());
    } catch (const std::exception& e) {
      in.thrown = e.what();
    } catch (...) {
      in.thrown = "an exception that is not a std::exception";
    }
    if (!obs) return out;
    if (!out) Throw(*obs, in, in.thrown);
    ++obs->calls_made;
    if (!out) return out;
    if (x.threats() > 0 || x.pilot_velocity_mps.norm() <= x.r_max_mps) {
      ++obs->bounded_cases;
      if (obs->sequence >= 0) obs->bounded_sequences.insert(obs->sequence);
    }
    if (const std::string why = Unbounded(x, *out); !why.empty() && !obs->bounded.found())
      obs->bounded = {Where(in.calls, x) + ": " + why, in.fed};
    if (PilotDomain(x)) ++obs->pilot_cases;
    if (const std::string why = NotPilot(x, *out); !why.empty() && !obs->pilot.found())
      obs->pilot = {Where(in.calls, x) + ": " + why, in.fed};
    return out;
  }

  bool Reset(Instance& in, Observer* obs, const std::string& where) const {
    in.fed.clear();
    in.calls = 0;
    if (obs) return obs->calls.Reset(*in.avoider, where);
    try {
      in.avoider->Reset();
      return true;
    } catch (...) {
      return false;
    }
  }

  // The predicates: "" when the lists pass, else why not. Each makes its own instances.

  // bounded, pilot, no_exceptions: lists[0] fed to one fresh instance.
  std::string Single(const std::string& property, const Lists& lists) const {
    Instance a = Make();
    for (const CaseInput& x : lists[0]) {
      const std::optional<AvoiderOutput> out = Call(a, x, nullptr);
      if (property == "no_exceptions" && !out) return Where(a.calls, x) + ": Command() threw: " + a.thrown;
      if (!out) continue;
      if (property == "bounded") {
        if (const std::string why = Unbounded(x, *out); !why.empty()) return Where(a.calls, x) + ": " + why;
      } else if (property == "pilot") {
        if (const std::string why = NotPilot(x, *out); !why.empty()) return Where(a.calls, x) + ": " + why;
      }
    }
    return "";
  }

  // reset: an instance fed every list but the last, with Reset() after each, then the last list
  // beside a fresh instance.
  std::string Reset(const Lists& lists, Observer* obs, int* compared = nullptr) const {
    Instance used = Make();
    for (std::size_t i = 0; i + 1 < lists.size(); ++i) {
      for (const CaseInput& x : lists[i]) Call(used, x, obs);
      if (!Reset(used, obs, "an instance after " + std::to_string(lists[i].size()) + " calls")) return "";
    }
    try {
      std::int64_t counted = 0;
      for (const engine::SolverStatusCount& s : used.avoider->solver_statuses()) counted = std::max(counted, s.count);
      if (counted > 0) return "solver_statuses() still counts " + std::to_string(counted) + " solve(s) after Reset()";
    } catch (const std::exception& e) {
      if (obs) obs->calls.Record("after Reset()", "solver_statuses()", e.what());
    }
    Instance fresh = Make();
    const std::size_t before = lists.size() - 1;
    for (const CaseInput& x : lists.back()) {
      const std::optional<AvoiderOutput> got = Call(used, x, obs), expected = Call(fresh, x, obs);
      if (compared) ++*compared;
      if (got && expected && !conformance::SameOutput(*got, *expected) && !Nondeterministic(lists.back(), fresh.calls)) {
        return "call " + std::to_string(fresh.calls) + " after Reset()" + Labelled(x) + ", having been fed " +
               std::to_string(before) + " sequence(s) before: " + Vec(got->velocity_mps) + ", where a fresh instance gives " +
               Vec(expected->velocity_mps);
      }
    }
    return "";
  }

  // deterministic, within a process: A made first and fed lists[0] with one of another
  // instance's calls (lists[1]) after each; B made later, after other allocations, fed lists[0]
  // from other addresses with two of the other's calls after each, in reverse. A's and B's outputs must be
  // the same bits.
  std::string Instances(const Lists& lists, Observer* obs, int* compared = nullptr) const {
    const std::vector<CaseInput>& s = lists[0];
    const std::vector<CaseInput>& t = lists[1];
    Instance other = Make(), a = Make();
    std::vector<std::optional<AvoiderOutput>> first;
    for (std::size_t i = 0; i < s.size(); ++i) {
      first.push_back(Call(a, s[i], obs));
      if (!t.empty()) Call(other, t[i % t.size()], obs);
    }
    std::vector<std::unique_ptr<char[]>> elsewhere;  // so that B lands at another address
    for (std::size_t n = 24; n < 4096; n *= 3) elsewhere.push_back(std::make_unique<char[]>(n));
    Instance b = Make();
    for (std::size_t i = 0; i < s.size(); ++i) {
      const std::optional<AvoiderOutput> second = Call(b, s[i], obs, 3);
      for (std::size_t r = 0; r < 2 && !t.empty(); ++r) Call(other, t[t.size() - 1 - (2 * i + r) % t.size()], obs);
      if (compared) ++*compared;
      if (first[i] && second && !conformance::SameOutput(*first[i], *second)) {
        return "call " + std::to_string(i + 1) + " of a sequence" + Labelled(s[i]) + ": " + Vec(first[i]->velocity_mps) +
               " from an instance made first, " + Vec(second->velocity_mps) +
               " from one made later, fed from other addresses, with other calls between";
      }
    }
    return "";
  }

  // Whether two fresh instances, fed `list` call by call in turn as the reset comparison feeds
  // its pair, differ within its first `calls` calls: then a difference after Reset() is the
  // avoider's nondeterminism (deterministic's to report), not state Reset() kept.
  bool Nondeterministic(const std::vector<CaseInput>& list, std::size_t calls) const {
    Instance a = Make(), b = Make();
    for (std::size_t i = 0; i < calls && i < list.size(); ++i) {
      const std::optional<AvoiderOutput> x = Call(a, list[i], nullptr), y = Call(b, list[i], nullptr);
      if (x && y && !conformance::SameOutput(*x, *y)) return true;
    }
    return false;
  }

  // What a fresh instance here gives for each call of `list`, as bits.
  nlohmann::ordered_json Outputs(const std::vector<CaseInput>& list) const {
    Instance a = Make();
    nlohmann::ordered_json out = nlohmann::ordered_json::array();
    for (const CaseInput& x : list) {
      const std::optional<AvoiderOutput> o = Call(a, x, nullptr);
      out.push_back(conformance::OutputBits(o ? &*o : nullptr));
    }
    return out;
  }

 private:
  void Throw(Observer& obs, const Instance& in, const std::string& what) const {
    obs.calls.Record(Where(in.calls, in.fed.back()), "Command()", what);
    if (!obs.thrown.found()) obs.thrown = {Where(in.calls, in.fed.back()) + ": Command() threw: " + what, in.fed};
  }

  std::string name_;
  engine::Config config_;
};

// Output bits, compared key by key (a parsed document may order its keys differently).
bool SameOutputBits(const nlohmann::ordered_json& a, const nlohmann::ordered_json& b) {
  for (const char* key : {"velocity_mps", "altitude_m", "status"}) {
    if (!a.contains(key) || !b.contains(key) || a[key] != b[key]) return false;
  }
  return true;
}

// Output bits as numbers: "(vx, vy)", with the altitude and status when they are not the usual.
std::string BitsText(const nlohmann::ordered_json& o) {
  auto number = [](const nlohmann::ordered_json& hex) {
    const std::uint64_t bits = std::strtoull(hex.get<std::string>().c_str(), nullptr, 16);
    double x;
    std::memcpy(&x, &bits, sizeof x);
    return x;
  };
  const double altitude = number(o["altitude_m"]);
  std::string text = Vec({number(o["velocity_mps"][0]), number(o["velocity_mps"][1])});
  if (!std::isnan(altitude)) text += ", altitude " + Exact(altitude);
  if (o["status"] != "ok") text += ", status " + o["status"].get<std::string>();
  return text;
}

// The first call at which two lists of output bits differ: "" if none.
std::string FirstDifference(const std::vector<CaseInput>& list, const nlohmann::ordered_json& here,
                            const nlohmann::ordered_json& there, const std::string& here_name, const std::string& there_name) {
  for (std::size_t i = 0; i < list.size() && i < here.size() && i < there.size(); ++i) {
    if (here[i].is_null() || there[i].is_null() || SameOutputBits(here[i], there[i])) continue;
    return "call " + std::to_string(i + 1) + " of a sequence" + Labelled(list[i]) + ": " + BitsText(here[i]) + " " + here_name +
           ", " + BitsText(there[i]) + " " + there_name;
  }
  return "";
}

nlohmann::ordered_json ListJson(const std::vector<CaseInput>& list) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const CaseInput& x : list) j.push_back(conformance::ToJson(x));
  return j;
}

std::vector<CaseInput> ListFromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array()) throw engine::InputError(where + ": must be an array of inputs");
  std::vector<CaseInput> out;
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(conformance::CaseFromJson(j[i], where + "/" + std::to_string(i)));
  return out;
}

// A counterexample as saa.avoider_case: what `--case FILE` replays.
nlohmann::ordered_json CaseJson(const std::string& avoider, const std::string& property, std::uint64_t seed,
                                const std::string& reason, const Lists& lists, const std::string& variant = "",
                                const nlohmann::ordered_json& outputs = nullptr) {
  nlohmann::ordered_json j = {{"schema", "saa.avoider_case"}, {"version", 1}, {"avoider", avoider},
                              {"property", property},         {"seed", seed}, {"reason", reason}};
  if (property == "reset") {
    nlohmann::ordered_json before = nlohmann::ordered_json::array();
    for (std::size_t i = 0; i + 1 < lists.size(); ++i) before.push_back(ListJson(lists[i]));
    j["before_reset"] = before;
    j["after_reset"] = ListJson(lists.back());
  } else if (property == "deterministic") {
    j["variant"] = variant;
    j["sequence"] = ListJson(lists[0]);
    if (variant == "instances") j["others"] = ListJson(lists[1]);
    if (variant == "process") j["outputs_elsewhere"] = outputs;
  } else {
    j["inputs"] = ListJson(lists[0]);
  }
  return j;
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

namespace {

constexpr int kProcessCost = 20;  // a shrink step that spawns a process counts this many evaluations

std::string Plural(std::size_t n, const char* one, const char* many) { return std::to_string(n) + " " + (n == 1 ? one : many); }

std::string Sizes(const Lists& lists) {
  const conformance::CaseSize s = conformance::SizeOf(lists);
  return Plural(s.calls - lists.size(), "call", "calls") + ", " + Plural(s.objects, "object", "objects");
}

// Shrinks a failing case and attaches it to the verdict.
void Attach(PropertyVerdict& v, const std::string& avoider, std::uint64_t seed, Lists lists, conformance::ShrinkShape shape,
            const std::function<std::string(const Lists&)>& fails, int budget, const std::string& variant = "",
            const std::function<nlohmann::ordered_json(const Lists&)>& outputs = nullptr) {
  const std::string from = Sizes(lists), first = v.detail;
  for (auto& l : lists) {
    for (CaseInput& x : l) x.label.clear();
  }
  const std::string reason = conformance::Shrink(lists, shape, fails, budget);
  const std::string to = Sizes(lists);
  v.detail =
      reason + " [" + (to == from ? "numbers simplified" : "shrunk from " + from + " to " + to) + "; first found: " + first + "]";
  v.counterexample =
      CaseJson(avoider, v.property, seed, reason, lists, variant, outputs ? outputs(lists) : nlohmann::ordered_json());
}

}  // namespace

Conformance CheckAvoider(const std::string& name, const engine::Config& config, const CheckOptions& options) {
  ValidateAvoiderConfig([&] {
    engine::Config c = config;
    c.avoider.name = name;
    return c;
  }(), "config");
  Conformance out;
  out.avoider = name;
  out.seed = options.seed;
  const Checker k(name, config);
  Observer obs;
  const int cases = std::max(1, options.cases);
  const int trials = std::max(1, cases / 50);
  auto stream = [&](std::uint64_t i, std::uint64_t part) {
    return engine::UniformSequence(options.seed, i, engine::Stream::kConformance, part);
  };

  // name
  PropertyVerdict name_v;
  {
    const std::unique_ptr<Avoider> a = MakeAvoider(name, config, "config");
    const std::string got(a->name());
    name_v = Verdict("name", "name() returns the registered name", got == name,
                     got == name ? "\"" + got + "\"" : "returns \"" + got + "\", registered as \"" + name + "\"");
  }
  name_v.cases = 1;
  // defaults
  PropertyVerdict defaults_v;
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
    defaults_v =
        Verdict("defaults", "builds from its defaults, which read back unchanged", why.empty(), why.empty() ? "ok" : why);
    defaults_v.cases = 1;
  }

  // Single inputs: the scripted scenes at three r_max, the degenerate ones, then random inputs,
  // all to one instance. bounded, reacts and no_exceptions are judged on them.
  std::vector<CaseInput> inputs;
  for (const double r_max : {1.5, 0.8, 3.0}) {
    for (CaseInput x : conformance::ScriptedScenes()) {
      x.r_max_mps = r_max;
      x.label += ", r_max " + Num(r_max) + " m/s";
      inputs.push_back(std::move(x));
    }
  }
  for (const CaseInput& x : conformance::DegenerateScenes()) inputs.push_back(x);
  const std::size_t scripted = inputs.size();
  int reacted = 0, with_threats = 0;
  {
    Instance a = k.Make();
    for (std::size_t i = 0; i < scripted + static_cast<std::size_t>(cases); ++i) {
      CaseInput random;
      if (i >= scripted) {  // drawn as it is fed: a long check keeps only the instance's recent history
        engine::UniformSequence u = stream(i - scripted, 0);
        random = conformance::RandomCase(u);
        random.label = "random input " + std::to_string(i - scripted);
      }
      const CaseInput& x = i < scripted ? inputs[i] : random;
      const std::optional<AvoiderOutput> o = k.Call(a, x, &obs);
      // Reacting is more than passing the pilot's command on, clipped to r_max or not.
      if (o && x.threats() > 0) {
        ++with_threats;
        reacted +=
            o->velocity_mps != x.pilot_velocity_mps && o->velocity_mps != engine::ClipSpeed(x.pilot_velocity_mps, x.r_max_mps);
      }
    }
  }
  // pilot: the scripted pilot with nothing around, and random inputs without objects.
  {
    Instance a = k.Make();
    CaseInput x = conformance::DegenerateScenes().front();
    x.label = "no threats and no tracks";
    x.objects.clear();
    x.scan = false;
    k.Call(a, x, &obs);
    for (int i = 0; i < std::max(1, cases / 4); ++i) {
      engine::UniformSequence u = stream(static_cast<std::uint64_t>(i), 1);
      x = conformance::RandomCase(u);
      x.objects.clear();
      x.scan = false;
      x.label = "random input without objects " + std::to_string(i);
      k.Call(a, x, &obs);
    }
  }

  // reset: per trial, an instance driven through 1–3 varied sequences (the follow-up mirrored,
  // many threats, a long run, another encounter), Reset(), then one and two follow-ups (with a
  // Reset() between) beside fresh instances.
  PropertyVerdict reset_v = Verdict("reset",
                                    "after varied sequences and Reset(), follow-up sequences give a fresh instance's "
                                    "commands; solver-status counts restart",
                                    true, "");
  {
    int compared = 0, sequences = 0;
    Lists failing;
    std::string why;
    for (int j = 0; j < trials && why.empty(); ++j) {
      engine::UniformSequence u = stream(static_cast<std::uint64_t>(j), 2);
      conformance::Draw d{u};
      std::vector<CaseInput> f1 = conformance::RandomSequence(u, d.Int(1, 60), 8);
      std::vector<CaseInput> f2 = conformance::RandomSequence(u, d.Int(1, 60), 8);
      std::vector<CaseInput> prefix;
      for (int n = d.Int(1, 3), i = 0; i < n; ++i) {
        const int kind = d.Int(0, 3);
        std::vector<CaseInput> part;
        if (kind == 0) {
          for (const CaseInput& x : f1) part.push_back(conformance::Mirrored(x));
        } else {
          part = conformance::RandomSequence(u,
                                             kind == 1   ? d.Int(10, 60)
                                             : kind == 2 ? d.Int(100, 250)
                                                         : d.Int(1, 60),
                                             kind == 1   ? 40
                                             : kind == 2 ? 4
                                                         : 8);
        }
        prefix.insert(prefix.end(), part.begin(), part.end());
      }
      for (CaseInput& x : prefix) x.label += ", before Reset()";
      for (Lists lists : {Lists{prefix, f1}, Lists{prefix, f1, f2}}) {
        obs.sequence = ++sequences;
        why = k.Reset(lists, &obs, &compared);
        if (!why.empty()) {
          failing = std::move(lists);
          break;
        }
      }
    }
    reset_v.cases = compared;
    reset_v.sequences = sequences;
    if (why.empty()) {
      reset_v.detail = Plural(static_cast<std::size_t>(sequences), "follow-up sequence", "follow-up sequences") + ", " +
                       std::to_string(compared) + " calls compared";
    } else {
      reset_v.pass = false;
      reset_v.detail = why;
      Attach(
          reset_v, name, options.seed, std::move(failing), {1}, [&](const Lists& l) { return k.Reset(l, nullptr); },
          options.shrink_budget);
    }
  }

  // deterministic: per trial, a sequence fed to two instances made at different times and places
  // with another instance's calls between; then every sequence again in a fresh process.
  PropertyVerdict deterministic_v = Verdict("deterministic",
                                            "bit-identical outputs from instances made at different times and places, fed "
                                            "the same sequences between other instances' calls, and from a fresh process",
                                            true, "");
  {
    int compared = 0;
    std::string why;
    Lists failing;
    // Trial j's sequence and the other instance's calls: a function of (seed, j).
    auto trial = [&](int j) {
      engine::UniformSequence u = stream(static_cast<std::uint64_t>(j), 3);
      conformance::Draw d{u};
      return Lists{conformance::RandomSequence(u, d.Int(1, 100), 8), conformance::RandomSequence(u, d.Int(1, 60), 8)};
    };
    int tried = 0;
    for (int j = 0; j < trials && why.empty(); ++j, ++tried) {
      Lists lists = trial(j);
      obs.sequence = 1000000 + j;  // numbered apart from the reset trials' sequences
      why = k.Instances(lists, &obs, &compared);
      if (!why.empty()) failing = std::move(lists);
    }
    deterministic_v.cases = compared;
    deterministic_v.sequences = tried;
    if (!why.empty()) {
      deterministic_v.pass = false;
      deterministic_v.detail = why;
      Attach(
          deterministic_v, name, options.seed, std::move(failing), {2}, [&](const Lists& l) { return k.Instances(l, nullptr); },
          options.shrink_budget, "instances");
    } else if (!options.other_process) {
      deterministic_v.detail = Plural(static_cast<std::size_t>(tried), "sequence", "sequences") + ", " +
                               std::to_string(compared) +
                               " calls compared within this process (no second process: not compared across processes)";
    } else {
      // The same sequences again, here (after everything above) and in a fresh process, in
      // batches: one process each, and memory bounded by a batch.
      constexpr int kBatch = 50;
      std::vector<CaseInput> failed;
      std::string first;
      for (int j0 = 0; j0 < trials && failed.empty(); j0 += kBatch) {
        std::vector<std::vector<CaseInput>> batch;
        nlohmann::ordered_json lists = nlohmann::ordered_json::array(), here = nlohmann::ordered_json::array();
        for (int j = j0; j < std::min(trials, j0 + kBatch); ++j) {
          batch.push_back(trial(j)[0]);
          lists.push_back(ListJson(batch.back()));
          here.push_back(k.Outputs(batch.back()));
        }
        const nlohmann::ordered_json there = options.other_process(lists);
        for (std::size_t i = 0; i < batch.size() && failed.empty(); ++i) {
          first = FirstDifference(batch[i], here[i], there.at(i), "in this process", "in a fresh one");
          if (!first.empty()) failed = batch[i];
        }
        deterministic_v.sequences += static_cast<int>(batch.size());
      }
      if (failed.empty()) {
        deterministic_v.detail = Plural(static_cast<std::size_t>(tried), "sequence", "sequences") + " across instances (" +
                                 std::to_string(compared) + " calls) and again in a fresh process";
      } else {
        deterministic_v.pass = false;
        deterministic_v.detail = first;
        auto fails = [&](const Lists& l) {
          try {
            return FirstDifference(l[0], k.Outputs(l[0]),
                                   options.other_process(nlohmann::ordered_json::array({ListJson(l[0])})).at(0),
                                   "in this process", "in a fresh one");
          } catch (const std::exception&) {
            return std::string();
          }
        };
        Attach(deterministic_v, name, options.seed, {failed}, {1}, fails, options.shrink_budget / kProcessCost, "process",
               [&](const Lists& l) { return k.Outputs(l[0]); });
      }
    }
  }

  // bounded, pilot and no_exceptions: their first failure anywhere above, shrunk from the
  // failing call alone or, when that passes, from everything its instance had been fed.
  auto single = [&](PropertyVerdict& v, const Found& f) {
    if (!f.found()) return;
    v.pass = false;
    v.detail = f.reason;
    auto fails = [&](const Lists& l) { return k.Single(v.property, l); };
    for (Lists lists : {Lists{{f.history.back()}}, Lists{f.history}}) {
      if (!fails(lists).empty()) return Attach(v, name, options.seed, std::move(lists), {1}, fails, options.shrink_budget);
    }
    v.detail = f.reason + " (it does not recur on a fresh instance fed the same calls: no counterexample)";
  };
  PropertyVerdict bounded_v =
      Verdict("bounded", "every command finite and within r_max", true,
              std::to_string(obs.bounded_cases) + " commands: " + std::to_string(scripted) + " scripted scenes, " +
                  std::to_string(cases) + " random inputs and " + Plural(obs.bounded_sequences.size(), "sequence", "sequences"));
  bounded_v.cases = obs.bounded_cases;
  bounded_v.sequences = static_cast<int>(obs.bounded_sequences.size());
  single(bounded_v, obs.bounded);
  PropertyVerdict pilot_v = Verdict("pilot", "with no threats, tracks or scan, a pilot within r_max is passed on exactly", true,
                                    std::to_string(obs.pilot_cases) + " inputs without objects");
  pilot_v.cases = obs.pilot_cases;
  single(pilot_v, obs.pilot);
  PropertyVerdict reacts_v =
      Verdict("reacts", "with threats, the command is not the pilot's (clipped to r_max or not) in more than 5 % of inputs",
              reacted * 20 > with_threats, "in " + std::to_string(reacted) + " of " + std::to_string(with_threats) + " inputs");
  reacts_v.cases = with_threats;

  // head_on and paper_scenario: closed-loop flights, each with a fresh instance.
  std::string head_on;
  for (const double offset : {0.0, 0.3, -1.0}) {
    const std::string why = Fly(name, config, HeadOnScenario(offset), obs.calls, "head-on, offset " + Num(offset) + " m");
    if (head_on.empty()) head_on = why;
  }
  const std::string paper = Fly(name, config, PaperScenario(), obs.calls, "the paper's scenario");

  PropertyVerdict thrown_v =
      Verdict("no_exceptions", "no exception escapes Command(), Reset() or solver_statuses()", obs.calls.count() == 0,
              obs.calls.count() == 0 ? std::to_string(obs.calls_made) + " calls"
                                     : std::to_string(obs.calls.count()) + " exception(s); first: " + obs.calls.first());
  thrown_v.cases = obs.calls_made;
  single(thrown_v, obs.thrown);
  PropertyVerdict head_on_v = Verdict("head_on", "the head-on encounters (offsets 0, 0.3, −1 m) are missed by more than 0.1 m",
                                      head_on.empty(), head_on.empty() ? "3 flights" : head_on);
  head_on_v.cases = 3;
  PropertyVerdict paper_v = Verdict("paper_scenario", "the paper's Section VI scenario is missed by more than 0.1 m",
                                    paper.empty(), paper.empty() ? "1 flight" : paper);
  paper_v.cases = 1;
  out.properties = {name_v, defaults_v, bounded_v, deterministic_v, pilot_v, reacts_v, reset_v, thrown_v, head_on_v, paper_v};
  return out;
}

std::string CounterexampleText(const nlohmann::ordered_json& c) {
  // Lists of inputs (and of lists) one element per line; everything else on its key's line.
  std::string out = "{\n";
  std::size_t left = c.size();
  for (const auto& [key, value] : c.items()) {
    out += "  " + nlohmann::ordered_json(key).dump() + ": ";
    const bool list = value.is_array() && !value.empty() && (value[0].is_object() || value[0].is_array() || value[0].is_null());
    if (!list) {
      out += value.dump();
    } else {
      out += "[\n";
      for (std::size_t i = 0; i < value.size(); ++i) {
        const nlohmann::ordered_json& e = value[i];
        if (e.is_array() && !e.empty()) {
          out += "    [\n";
          for (std::size_t k = 0; k < e.size(); ++k) out += "      " + e[k].dump() + (k + 1 < e.size() ? ",\n" : "\n");
          out += "    ]";
        } else {
          out += "    " + e.dump();
        }
        out += i + 1 < value.size() ? ",\n" : "\n";
      }
      out += "  ]";
    }
    out += --left ? ",\n" : "\n";
  }
  return out + "}\n";
}

PropertyVerdict ReplayCase(const std::string& name, const engine::Config& config, const nlohmann::json& c,
                           const std::string& file) {
  if (!c.is_object() || c.value("schema", "") != "saa.avoider_case") {
    throw engine::InputError(file + ": not a counterexample (\"schema\": \"saa.avoider_case\")");
  }
  const std::string property = c.value("property", "");
  const Checker k(name, config);
  auto list = [&](const char* key) {
    if (!c.contains(key)) throw engine::InputError(file + ": /" + key + ": missing");
    return ListFromJson(c[key], file + ": /" + key);
  };
  PropertyVerdict v;
  v.property = property;
  std::string why;
  if (property == "bounded" || property == "pilot" || property == "no_exceptions") {
    const Lists lists = {list("inputs")};
    v.claim = "the counterexample's inputs, in order, to a fresh instance";
    why = k.Single(property, lists);
    v.cases = static_cast<int>(lists[0].size());
  } else if (property == "reset") {
    Lists lists;
    const nlohmann::json& before = c.contains("before_reset") ? c["before_reset"] : nlohmann::json();
    if (!before.is_array()) throw engine::InputError(file + ": /before_reset: must be an array of sequences");
    for (std::size_t i = 0; i < before.size(); ++i)
      lists.push_back(ListFromJson(before[i], file + ": /before_reset/" + std::to_string(i)));
    lists.push_back(list("after_reset"));
    v.claim = "the counterexample's sequences, each followed by Reset(), then its follow-up beside a fresh instance";
    why = k.Reset(lists, nullptr);
    v.sequences = static_cast<int>(lists.size());
  } else if (property == "deterministic") {
    const std::string variant = c.value("variant", "");
    const std::vector<CaseInput> s = list("sequence");
    if (variant == "instances") {
      v.claim = "the counterexample's sequence to instances made at different times and places, between other calls";
      why = k.Instances({s, list("others")}, nullptr);
    } else if (variant == "process") {
      if (!c.contains("outputs_elsewhere") || !c["outputs_elsewhere"].is_array()) {
        throw engine::InputError(file + ": /outputs_elsewhere: must be an array of outputs");
      }
      v.claim = "the counterexample's sequence in this process, against the outputs the checking process recorded";
      why = FirstDifference(s, k.Outputs(s), nlohmann::ordered_json(c["outputs_elsewhere"]), "in this process",
                            "in the checking process");
    } else {
      throw engine::InputError(file + ": /variant: must be \"instances\" or \"process\"");
    }
    v.sequences = 1;
  } else {
    throw engine::InputError(file + ": /property: \"" + property +
                             "\" has no replayable counterexamples (bounded, deterministic, pilot, reset, no_exceptions)");
  }
  v.pass = why.empty();
  v.detail = v.pass ? "holds" : why;
  return v;
}

nlohmann::ordered_json OutputsOf(const std::string& name, const engine::Config& config, const nlohmann::json& lists) {
  const Checker k(name, config);
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  if (!lists.is_array()) throw engine::InputError("outputs: the lists must be an array");
  for (std::size_t i = 0; i < lists.size(); ++i) out.push_back(k.Outputs(ListFromJson(lists[i], "/" + std::to_string(i))));
  return out;
}

}  // namespace saa::avoiders
