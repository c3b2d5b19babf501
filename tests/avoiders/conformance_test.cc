// The conformance check finds each fault it claims to, on every seed: in-process avoiders with
// one fault each (the plugin tests in tests/cli/plugin_test.cc cover NaN, exceptions, Reset and
// seven realistic faults, through the CLI and a second process). Its inputs cover the domain
// they promise and replay exactly; shrinking keeps a failure and never grows it; the same seed
// gives the same verdicts; and the shared scenarios are ones the pilot alone fails.

#include "avoiders/conformance.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstring>
#include <map>

#include "avoiders/avoider.h"
#include "avoiders/conformance_cases.h"
#include "engine/json_input.h"
#include "engine/simulation.h"

namespace saa::avoiders {
namespace {

using conformance::CaseInput;
using conformance::Lists;

enum class Fault { kNone, kWrongName, kSharedState, kNudgesThePilot, kFixedSpeedLimit, kNeverReacts, kLatch };

struct Settings {};

// Sidesteps the first threat at r_max, but for its fault.
class Faulty final : public Avoider {
 public:
  explicit Faulty(Fault f, std::string name) : f_(f), name_(std::move(name)) {}
  std::string_view name() const override { return f_ == Fault::kWrongName ? "another_name" : std::string_view(name_); }
  void Reset() override { calls_since_reset_ = 0; }  // kLatch: latched_ survives
  AvoiderOutput Command(const AvoiderInput& in) override {
    AvoiderOutput out;
    out.velocity_mps = in.pilot_velocity_mps;
    if (f_ == Fault::kNudgesThePilot) out.velocity_mps *= 0.999;
    if (f_ == Fault::kNeverReacts) out.velocity_mps = engine::ClipSpeed(out.velocity_mps, in.r_max_mps);
    if (in.threats.empty() || f_ == Fault::kNeverReacts) return out;
    Eigen::Vector2d away = in.uav_position_m - in.threats[0].position_m;
    away = away.norm() > 0 ? Eigen::Vector2d(away.normalized()) : Eigen::Vector2d(1.0, 0.0);
    Eigen::Vector2d v = 1.5 * Eigen::Vector2d(away.y(), -away.x());
    if (f_ == Fault::kSharedState) v *= 1.0 - 1e-3 * static_cast<double>(shared_calls_++ % 2);  // shared by all instances
    if (f_ == Fault::kLatch && ++calls_since_reset_ >= 30) latched_ = true;                     // after 30 calls in a row
    if (latched_) v = -v;
    out.velocity_mps = f_ == Fault::kFixedSpeedLimit ? engine::ClipSpeed(v, 1.5) : engine::ClipSpeed(v, in.r_max_mps);
    return out;
  }

 private:
  static inline std::atomic<long> shared_calls_{0};
  Fault f_;
  std::string name_;
  int calls_since_reset_ = 0;
  bool latched_ = false;
};

void Register(const std::string& name, Fault f) {
  if (FindAvoider(name)) return;  // registered by an earlier test of this binary
  RegisterAvoider(AvoiderType<Settings>{
      name, "a faulty avoider for tests",
      [](SettingsReader r) {
        r.Finish();
        return Settings{};
      },
      [](const Settings&) { return nlohmann::ordered_json::object(); },
      [f, name](const Settings&) -> std::unique_ptr<Avoider> { return std::make_unique<Faulty>(f, name); }});
}

const std::vector<std::tuple<std::string, Fault, std::string>>& Faults() {
  static const std::vector<std::tuple<std::string, Fault, std::string>> faults = {
      {"faulty_name", Fault::kWrongName, "name"},        {"faulty_shared_state", Fault::kSharedState, "deterministic"},
      {"faulty_pilot", Fault::kNudgesThePilot, "pilot"}, {"faulty_speed_limit", Fault::kFixedSpeedLimit, "bounded"},
      {"faulty_inert", Fault::kNeverReacts, "reacts"},   {"faulty_latch", Fault::kLatch, "reset"},
  };
  for (const auto& [name, fault, property] : faults) Register(name, fault);
  Register("faulty_none", Fault::kNone);
  return faults;
}

std::map<std::string, const PropertyVerdict*> ByProperty(const Conformance& c) {
  std::map<std::string, const PropertyVerdict*> v;
  for (const PropertyVerdict& p : c.properties) v[p.property] = &p;
  return v;
}

// Each fault fails its property and only it (head_on and paper_scenario aside: a sidestep at a
// fixed side need not resolve them), with a counterexample that replays as a failure here and
// passes on the same avoider without the fault.
void ExpectEachFaultFailsItsProperty(std::uint64_t seed) {
  SCOPED_TRACE("seed " + std::to_string(seed));
  CheckOptions options;
  options.seed = seed;
  for (const auto& [name, fault, property] : Faults()) {
    SCOPED_TRACE(name);
    const Conformance c = CheckAvoider(name, {}, options);
    const auto v = ByProperty(c);
    ASSERT_EQ(v.size(), 10u);
    EXPECT_FALSE(v.at(property)->pass) << v.at(property)->detail;
    for (const char* other : {"name", "defaults", "bounded", "deterministic", "pilot", "reacts", "reset", "no_exceptions"}) {
      if (other != property) {
        EXPECT_TRUE(v.at(other)->pass) << other << ": " << v.at(other)->detail;
      }
    }
    const nlohmann::ordered_json& ce = v.at(property)->counterexample;
    if (property == "name" || property == "reacts") {
      EXPECT_TRUE(ce.is_null());
      continue;
    }
    ASSERT_FALSE(ce.is_null()) << v.at(property)->detail;
    EXPECT_EQ(ce["property"], property);
    const nlohmann::json parsed = nlohmann::json::parse(CounterexampleText(ce));  // the printed form is the case
    EXPECT_FALSE(ReplayCase(name, {}, parsed, "case.json").pass);
    EXPECT_TRUE(ReplayCase("faulty_none", {}, parsed, "case.json").pass)
        << ReplayCase("faulty_none", {}, parsed, "case.json").detail;
  }
}

TEST(Conformance, EachFaultFailsItsPropertyWithAReplayableCounterexample) { ExpectEachFaultFailsItsProperty(1); }

TEST(ConformanceStatistical, EachFaultFailsItsPropertyOnEverySeed) {
  for (std::uint64_t seed = 2; seed <= 21; ++seed) ExpectEachFaultFailsItsProperty(seed);
}

TEST(Conformance, TheFaultFreeAvoiderPasses) {
  Faults();
  const Conformance c = CheckAvoider("faulty_none");
  for (const PropertyVerdict& p : c.properties) {
    if (p.property != "head_on" && p.property != "paper_scenario") {
      EXPECT_TRUE(p.pass) << p.property << ": " << p.detail;
    }
  }
}

// The shrunk reset case is the smallest that fails: the 30 calls that latch, Reset(), one call.
TEST(Conformance, AResetCounterexampleShrinksToTheCallsThatMatter) {
  Faults();
  const Conformance c = CheckAvoider("faulty_latch");
  const nlohmann::ordered_json& ce = ByProperty(c).at("reset")->counterexample;
  ASSERT_EQ(ce["before_reset"].size(), 1u) << ce.dump();
  EXPECT_EQ(ce["before_reset"][0].size(), 30u);
  EXPECT_EQ(ce["after_reset"].size(), 1u);
  for (const auto& x : ce["after_reset"]) EXPECT_EQ(x["objects"].size(), 1u);
}

TEST(Conformance, TheSameSeedGivesTheSameVerdictsAndCounterexamples) {
  Faults();
  CheckOptions options;
  options.seed = 5;
  options.cases = 300;
  // (Not faulty_shared_state: its outputs depend on every call any instance got before, in
  // this process, which is its fault.)
  for (const char* name : {"faulty_speed_limit", "faulty_latch", "faulty_pilot"}) {
    const Conformance a = CheckAvoider(name, {}, options), b = CheckAvoider(name, {}, options);
    ASSERT_EQ(a.properties.size(), b.properties.size());
    for (std::size_t i = 0; i < a.properties.size(); ++i) {
      EXPECT_EQ(a.properties[i].pass, b.properties[i].pass);
      EXPECT_EQ(a.properties[i].detail, b.properties[i].detail);
      EXPECT_EQ(a.properties[i].counterexample, b.properties[i].counterexample);
    }
  }
}

TEST(Conformance, CountsWhatEachPropertyTried) {
  CheckOptions options;
  options.cases = 400;
  const Conformance c = CheckAvoider("guidance", {}, options);
  const auto v = ByProperty(c);
  EXPECT_GE(v.at("bounded")->cases, 614 + 400);  // the scripted scenes and every random input, at least
  EXPECT_GT(v.at("bounded")->sequences, 0);
  EXPECT_EQ(v.at("reset")->sequences, 2 * (400 / 50));
  EXPECT_EQ(v.at("deterministic")->sequences, 400 / 50);  // no second process in a unit test
  EXPECT_GT(v.at("pilot")->cases, 50);
  EXPECT_NE(v.at("deterministic")->detail.find("not compared across processes"), std::string::npos);
}

// The random inputs reach every corner the domain promises, within a few thousand draws.
TEST(ConformanceCases, RandomInputsCoverTheDomain) {
  std::map<std::string, int> seen;
  for (std::uint64_t i = 0; i < 4000; ++i) {
    engine::UniformSequence u(3, i, engine::Stream::kConformance);
    const CaseInput c = conformance::RandomCase(u);
    const double pilot = c.pilot_velocity_mps.norm();
    seen["no objects"] += c.objects.empty();
    seen["more than 16 objects"] += c.objects.size() > 16;
    seen["no scan"] += !c.scan;
    seen["pilot beyond r_max"] += pilot > c.r_max_mps;
    seen["pilot at rest"] += pilot == 0;
    seen["UAV at rest"] += c.uav_velocity_mps.isZero();
    seen["r_max under 0.1 m/s"] += c.r_max_mps < 0.1;
    seen["UAV over 10 km out"] += c.uav_position_m.norm() > 1e4;
    seen["an odd UAV radius"] += c.uav_radius_m != 1.5;
    for (std::size_t k = 0; k < c.objects.size(); ++k) {
      const auto& o = c.objects[k];
      const double range = (o.position_m - c.uav_position_m).norm();
      seen["object at the UAV's centre"] += range == 0;
      seen["object within 1 mm"] += range > 0 && range < 1e-3;
      seen["object inside the UAV's radius"] += range < c.uav_radius_m;
      seen["object over 1 km away"] += range > 1e3;
      seen["object at rest"] += o.velocity_mps.isZero();
      seen["object faster than 20 m/s"] += o.velocity_mps.norm() > 20;
      seen["object of zero radius"] += o.radius_m == 0;
      seen["untracked threat"] += o.threat && !o.tracked;
      seen["track id over 1000"] += o.track_id > 1000;
      for (std::size_t j = 0; j < k; ++j) seen["coincident objects"] += c.objects[j].position_m == o.position_m;
    }
    seen["full-precision r_max"] += static_cast<double>(static_cast<float>(c.r_max_mps)) != c.r_max_mps;
  }
  for (const char* corner : {"no objects",
                             "more than 16 objects",
                             "no scan",
                             "pilot beyond r_max",
                             "pilot at rest",
                             "UAV at rest",
                             "r_max under 0.1 m/s",
                             "UAV over 10 km out",
                             "an odd UAV radius",
                             "object at the UAV's centre",
                             "object within 1 mm",
                             "object inside the UAV's radius",
                             "object over 1 km away",
                             "object at rest",
                             "object faster than 20 m/s",
                             "object of zero radius",
                             "untracked threat",
                             "track id over 1000",
                             "coincident objects",
                             "full-precision r_max"}) {
    EXPECT_GE(seen[corner], 10) << corner;
  }
}

// A case printed as JSON and read back is the same case, and it builds the same input bits.
TEST(ConformanceCases, CasesRoundTripThroughJsonExactly) {
  for (std::uint64_t i = 0; i < 300; ++i) {
    engine::UniformSequence u(9, i, engine::Stream::kConformance);
    const CaseInput c = conformance::RandomCase(u);
    const CaseInput back = conformance::CaseFromJson(nlohmann::json::parse(conformance::ToJson(c).dump()), "case");
    ASSERT_TRUE(back == c) << conformance::ToJson(c).dump();
    const conformance::Materialized a(c), b(back, 2);
    ASSERT_EQ(a.input().threats.size(), b.input().threats.size());
    for (std::size_t k = 0; k < a.input().threats.size(); ++k) {
      const engine::Engagement &x = a.input().threats[k].engagement, &y = b.input().threats[k].engagement;
      EXPECT_EQ(std::memcmp(&x.ttc_s, &y.ttc_s, sizeof x.ttc_s), 0);
      EXPECT_EQ(std::memcmp(&x.rd_m, &y.rd_m, sizeof x.rd_m), 0);
    }
    EXPECT_EQ(a.input().tracks.size(), b.input().tracks.size());
    EXPECT_EQ(a.input().scan != nullptr, c.scan);
    if (c.scan) {
      EXPECT_EQ(a.input().scan->range_m, b.input().scan->range_m);
    }
  }
}

TEST(ConformanceCases, AMalformedCaseNamesTheKey) {
  nlohmann::json j = conformance::ToJson(conformance::DegenerateScenes()[2]);
  j["objects"][0]["radius"] = 1.0;
  try {
    conformance::CaseFromJson(j, "case.json: /inputs/0");
    FAIL() << "an unknown key was accepted";
  } catch (const engine::InputError& e) {
    EXPECT_STREQ(e.what(), "case.json: /inputs/0/objects/0/radius: unknown key");
  }
  j = conformance::ToJson(conformance::DegenerateScenes()[2]);
  j.erase("r_max_mps");
  EXPECT_THROW(conformance::CaseFromJson(j, "case"), engine::InputError);
}

// Shrinking keeps the failure, never grows the case, and reaches the minimum on a known rule:
// "some call has at least three threats within 20 m" needs one call with exactly three objects.
TEST(ConformanceCases, ShrinkingKeepsTheFailureAndReachesTheMinimum) {
  auto fails = [](const Lists& l) {
    for (const CaseInput& x : l[0]) {
      int near = 0;
      for (const auto& o : x.objects) near += o.threat && (o.position_m - x.uav_position_m).norm() < 20;
      if (near >= 3) return std::string("three threats");
    }
    return std::string();
  };
  int shrunk = 0;
  for (std::uint64_t i = 0; i < 60; ++i) {
    engine::UniformSequence u(11, i, engine::Stream::kConformance);
    Lists lists = {conformance::RandomSequence(u, 1 + static_cast<int>(i % 40), 12)};
    engine::UniformSequence v(12, i, engine::Stream::kConformance);
    lists[0].push_back(conformance::RandomCase(v));
    if (fails(lists).empty()) continue;
    ++shrunk;
    const conformance::CaseSize before = conformance::SizeOf(lists);
    EXPECT_FALSE(conformance::Shrink(lists, {1}, fails, 5000).empty());
    EXPECT_FALSE(fails(lists).empty());
    EXPECT_LE(conformance::SizeOf(lists), before);
    ASSERT_EQ(lists[0].size(), 1u);
    EXPECT_EQ(lists[0][0].objects.size(), 3u);
    EXPECT_EQ(lists[0][0].uav_position_m, Eigen::Vector2d::Zero());
  }
  EXPECT_GT(shrunk, 10);
}

TEST(Conformance, TheSharedScenariosAreCollisionsForThePilotAlone) {
  for (const engine::Config& c : {HeadOnScenario(0.0), HeadOnScenario(0.3), HeadOnScenario(-1.0), PaperScenario()}) {
    engine::Simulation sim(c, nullptr);
    sim.Run();
    EXPECT_TRUE(sim.metrics().collision());
    EXPECT_EQ(c.perception.mode, engine::PerceptionMode::kGroundTruth);
  }
}

}  // namespace
}  // namespace saa::avoiders
