// The conformance check finds each fault it claims to: in-process avoiders with one fault each
// (the plugin tests in tests/cli/plugin_test.cc cover NaN, exceptions and Reset), and the shared
// scenarios are ones the pilot alone fails.

#include "avoiders/conformance.h"

#include <gtest/gtest.h>

#include <atomic>

#include "avoiders/avoider.h"
#include "engine/simulation.h"

namespace saa::avoiders {
namespace {

enum class Fault { kWrongName, kSharedState, kNudgesThePilot, kFixedSpeedLimit, kNeverReacts };

struct Settings {};

// Sidesteps every threat to the right at r_max, but for its fault.
class Faulty final : public Avoider {
 public:
  explicit Faulty(Fault f, std::string name) : f_(f), name_(std::move(name)) {}
  std::string_view name() const override { return f_ == Fault::kWrongName ? "another_name" : std::string_view(name_); }
  AvoiderOutput Command(const AvoiderInput& in) override {
    AvoiderOutput out;
    out.velocity_mps = in.pilot_velocity_mps;
    if (f_ == Fault::kNudgesThePilot) out.velocity_mps *= 0.999;
    if (in.threats.empty() || f_ == Fault::kNeverReacts) return out;
    const Eigen::Vector2d away = (in.uav_position_m - in.threats[0].position_m).normalized();
    Eigen::Vector2d v = 1.5 * Eigen::Vector2d(away.y(), -away.x());
    if (f_ == Fault::kSharedState) v *= 1.0 - 1e-3 * static_cast<double>(calls_++ % 2);  // shared by all instances
    out.velocity_mps = f_ == Fault::kFixedSpeedLimit ? engine::ClipSpeed(v, 1.5) : engine::ClipSpeed(v, in.r_max_mps);
    return out;
  }

 private:
  static inline std::atomic<long> calls_{0};
  Fault f_;
  std::string name_;
};

void Register(const std::string& name, Fault f) {
  RegisterAvoider(AvoiderType<Settings>{
      name, "a faulty avoider for tests",
      [](SettingsReader r) {
        r.Finish();
        return Settings{};
      },
      [](const Settings&) { return nlohmann::ordered_json::object(); },
      [f, name](const Settings&) -> std::unique_ptr<Avoider> { return std::make_unique<Faulty>(f, name); }});
}

std::map<std::string, bool> Verdicts(const std::string& name) {
  std::map<std::string, bool> v;
  for (const PropertyVerdict& p : CheckAvoider(name).properties) v[p.property] = p.pass;
  return v;
}

TEST(Conformance, EachFaultFailsItsProperty) {
  const std::vector<std::tuple<std::string, Fault, std::string>> cases = {
      {"faulty_name", Fault::kWrongName, "name"},
      {"faulty_shared_state", Fault::kSharedState, "deterministic"},
      {"faulty_pilot", Fault::kNudgesThePilot, "pilot"},
      {"faulty_speed_limit", Fault::kFixedSpeedLimit, "bounded"},
      {"faulty_inert", Fault::kNeverReacts, "reacts"},
  };
  for (const auto& [name, fault, property] : cases) {
    Register(name, fault);
    const auto v = Verdicts(name);
    EXPECT_FALSE(v.at(property)) << name;
    for (const char* other : {"name", "defaults", "deterministic", "pilot", "reset", "no_exceptions"}) {
      if (other != property) {
        EXPECT_TRUE(v.at(other)) << name << ": " << other;
      }
    }
  }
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
