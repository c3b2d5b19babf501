// The registration API: an avoider registered from outside the built-in table gets the
// built-ins' treatment (config checks, defaults, documentation), and a bad registration is
// refused with the check it failed.

#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>

#include "avoiders/avoider.h"
#include "engine/settings.h"
#include "engine/json_input.h"

namespace saa::avoiders {
namespace {

struct SlowSettings {
  double factor = 0.5;
};

class Slow final : public Avoider {
 public:
  explicit Slow(const SlowSettings& s, std::string name) : s_(s), name_(std::move(name)) {}
  std::string_view name() const override { return name_; }
  AvoiderOutput Command(const AvoiderInput& in) override {
    AvoiderOutput out;
    out.velocity_mps = engine::ClipSpeed(s_.factor * in.pilot_velocity_mps, in.r_max_mps);
    return out;
  }
  double factor() const { return s_.factor; }

 private:
  SlowSettings s_;
  std::string name_;
};

AvoiderType<SlowSettings> SlowType(const std::string& name) {
  return {name, "scales the pilot's command down",
          [](SettingsReader r) {
            SlowSettings s;
            r.Number("factor", s.factor, Between(0.0, 1.0), "share of the pilot's command kept");
            r.Finish();
            return s;
          },
          [](const SlowSettings& s) { return nlohmann::ordered_json{{"factor", s.factor}}; },
          [name](const SlowSettings& s) -> std::unique_ptr<Avoider> { return std::make_unique<Slow>(s, name); }};
}

std::string Refusal(AvoiderRegistration r) {
  try {
    RegisterAvoider(std::move(r));
  } catch (const engine::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Registry, ARegisteredAvoiderIsConfiguredLikeABuiltIn) {
  RegisterAvoider(SlowType("slow_test"));
  const std::vector<std::string> names = AvoiderNames();
  EXPECT_EQ(names.front(), "none");
  EXPECT_EQ(names.back(), "slow_test");  // after the built-ins
  ASSERT_NE(FindAvoider("slow_test"), nullptr);
  EXPECT_EQ(FindAvoider("slow_test")->plugin, "");
  // Defaults.
  EXPECT_EQ(AvoiderDefaults()["slow_test"], (nlohmann::ordered_json{{"factor", 0.5}}));
  // Its section configures it.
  engine::Config c;
  c.avoider.name = "slow_test";
  c.avoider.sections["slow_test"] = {{"factor", 0.25}};
  ValidateAvoiderConfig(c, "f.json");
  const auto a = MakeAvoider("slow_test", c);
  EXPECT_EQ(dynamic_cast<Slow&>(*a).factor(), 0.25);
  // Its section is checked like a built-in's: file, pointer, rule; unknown keys with a suggestion.
  c.avoider.sections["slow_test"] = {{"factor", 2.0}};
  try {
    ValidateAvoiderConfig(c, "f.json");
    ADD_FAILURE() << "accepted factor 2";
  } catch (const engine::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("f.json: /avoider/slow_test/factor"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("must be in [0, 1]"), std::string::npos) << e.what();
  }
  c.avoider.sections["slow_test"] = {{"facter", 0.5}};
  try {
    ValidateAvoiderConfig(c, "f.json");
    ADD_FAILURE() << "accepted an unknown key";
  } catch (const engine::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean \"factor\""), std::string::npos) << e.what();
  }
  // The config reference documents its keys.
  engine::settings::KeyRecorder recorder;
  DocumentAvoiders();
  const auto& keys = recorder.keys();
  EXPECT_TRUE(std::any_of(keys.begin(), keys.end(), [](const auto& k) {
    return k.pointer == "/avoider/slow_test/factor" && k.doc == "share of the pilot's command kept" && k.default_value == 0.5;
  }));
}

TEST(Registry, BadRegistrationsAreRefusedWithTheCheckTheyFail) {
  EXPECT_NE(Refusal(SlowType("Bad-Name")).find("a name must match [a-z][a-z0-9_]*"), std::string::npos);
  EXPECT_NE(Refusal(SlowType("")).find("a name must match"), std::string::npos);
  EXPECT_NE(Refusal(SlowType("guidance")).find("the name is taken by a built-in avoider"), std::string::npos);
  // A factory that throws on the defaults.
  AvoiderType<SlowSettings> throws = SlowType("throws_test");
  throws.make = [](const SlowSettings&) -> std::unique_ptr<Avoider> { throw std::runtime_error("needs a model file"); };
  EXPECT_NE(Refusal(throws).find("does not build from its defaults: needs a model file"), std::string::npos);
  // A reader that rejects its own defaults' JSON (write and read disagree on a key).
  AvoiderType<SlowSettings> mismatch = SlowType("mismatch_test");
  mismatch.write = [](const SlowSettings& s) { return nlohmann::ordered_json{{"gain", s.factor}}; };
  EXPECT_NE(Refusal(mismatch).find("/avoider/mismatch_test/gain"), std::string::npos);
  // A writer that does not give the settings back (it halves the factor).
  AvoiderType<SlowSettings> lossy = SlowType("lossy_test");
  lossy.write = [](const SlowSettings& s) { return nlohmann::ordered_json{{"factor", s.factor / 2}}; };
  EXPECT_NE(Refusal(lossy).find("reading its default settings back gives other settings"), std::string::npos);
  for (const char* n : {"throws_test", "mismatch_test", "lossy_test"}) EXPECT_EQ(FindAvoider(n), nullptr) << n;
}

}  // namespace
}  // namespace saa::avoiders
