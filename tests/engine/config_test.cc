#include "engine/config.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace saa::engine {
namespace {

using nlohmann::json;

std::string ErrorOf(const json& j) {
  try {
    ConfigFromJson(j, "x.json");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, EmptyObjectGivesTheDefaults) { EXPECT_EQ(ConfigFromJson(json::object(), "x.json"), Config{}); }

TEST(Config, RoundTripsThroughJson) {
  Config c;
  c.control.attitude_frame = AttitudeFrame::kActualYaw;
  c.scenario.uav.yaw_deg = 45.0;
  c.scenario.pilot.model = PilotModel::kSchedule;
  c.scenario.pilot.steps = {{0.0, {1, 0}}, {2.5, {0, -1}}};
  c.scenario.objects.push_back({{3, 4}, {0, 0}, 0.5});
  c.sim.dt_s = 5e-4;
  const json j = json::parse(ConfigToJson(c).dump());
  EXPECT_EQ(ConfigFromJson(j, "x.json"), c);
  EXPECT_EQ(ConfigFromJson(json::parse(ConfigToJson(Config{}).dump()), "x.json"), Config{});
}

TEST(Config, UnknownKeySuggestsTheNearestKnownKey) {
  const std::string e = ErrorOf({{"scenario", {{"uav", {{"altitud_m", 3}}}}}});
  EXPECT_NE(e.find("x.json: /scenario/uav/altitud_m: unknown key"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean \"altitude_m\"?"), std::string::npos) << e;
  EXPECT_NE(ErrorOf({{"zone", json::object()}}).find("did you mean \"zones\"?"), std::string::npos);
}

TEST(Config, WrongTypeNamesPointerValueAndRule) {
  EXPECT_EQ(ErrorOf({{"scenario", {{"duration_s", "30"}}}}), "x.json: /scenario/duration_s = \"30\": must be a number");
  EXPECT_EQ(ErrorOf({{"scenario", {{"uav", {{"position_m", {1, 2, 3}}}}}}}),
            "x.json: /scenario/uav/position_m = [1,2,3]: must be an array of two numbers [x, y]");
  EXPECT_EQ(ErrorOf({{"control", {{"attitude_frame", "body"}}}}),
            "x.json: /control/attitude_frame = \"body\": must be one of \"desired_yaw\", \"actual_yaw\"");
}

TEST(Config, NegativeRadiusIsRejectedAtItsIndex) {
  json j = {{"scenario", {{"objects", {{{"position_m", {1, 1}}, {"radius_m", 1.0}}, {{"radius_m", -1.0}}}}}}};
  EXPECT_EQ(ErrorOf(j), "x.json: /scenario/objects/1/radius_m = -1.0: must be > 0");
}

TEST(Config, ZoneOrderingIsEnforced) {
  EXPECT_EQ(ErrorOf({{"zones", {{"gamma3_m", 1.0}}}}), "x.json: /zones/gamma3_m = 1.0: must be > gamma4_m = 1.5");
  EXPECT_EQ(ErrorOf({{"zones", {{"gamma2_m", 11.5}}}}), "x.json: /zones/gamma2_m = 11.5: must be > gamma3_m = 11.5");
  EXPECT_EQ(ErrorOf({{"zones", {{"gamma1_m", 20.0}}}}), "x.json: /zones/gamma1_m = 20.0: must be >= gamma2_m = 21.5");
  EXPECT_EQ(ErrorOf({{"zones", {{"gamma1_m", 21.5}}}}), "");  // γ2 ≤ γ1 allows equality
}

TEST(Config, LoopRatesMustDivideTheDynamicsRate) {
  EXPECT_NE(ErrorOf({{"control", {{"velocity_rate_hz", 300}}}}).find("/control/velocity_rate_hz = 300: must divide"),
            std::string::npos);
  EXPECT_NE(ErrorOf({{"control", {{"attitude_rate_hz", 2000}}}}).find("/control/attitude_rate_hz"), std::string::npos);
  EXPECT_EQ(ErrorOf({{"sim", {{"dt_s", 5e-4}}}, {"control", {{"attitude_rate_hz", 2000}}}}), "");
}

TEST(Config, VehicleMustBeAbleToHover) {
  EXPECT_NE(ErrorOf({{"vehicle", {{"rotor_speed_max_radps", 200}}}}).find("must exceed the hover speed"), std::string::npos);
}

TEST(Config, PilotKeysDependOnTheModel) {
  EXPECT_NE(ErrorOf({{"scenario", {{"pilot", {{"model", "constant"}, {"steps", json::array()}}}}}})
                .find("/scenario/pilot/steps: unknown key"),
            std::string::npos);
  EXPECT_EQ(ErrorOf({{"scenario", {{"pilot", {{"model", "schedule"}}}}}}),
            "x.json: /scenario/pilot/steps: required when model is \"schedule\"");
  const json late_then_early = {{"model", "schedule"},
                                {"steps", {{{"t_s", 2.0}, {"velocity_mps", {1, 0}}}, {{"t_s", 1.0}, {"velocity_mps", {0, 1}}}}}};
  EXPECT_EQ(ErrorOf({{"scenario", {{"pilot", late_then_early}}}}),
            "x.json: /scenario/pilot/steps/1/t_s = 1.0: must not be earlier than the previous step's t_s");
}

TEST(Config, NonObjectSectionIsRejected) {
  EXPECT_EQ(ErrorOf({{"zones", 3}}), "x.json: /zones = 3: must be an object");
  EXPECT_EQ(ErrorOf(json::array()), "x.json: / = []: must be an object");
}

TEST(Config, MalformedFileNamesTheFile) {
  const std::string path = ::testing::TempDir() + "/bad.json";
  std::ofstream(path) << "{\"zones\": {";
  try {
    LoadConfig(path);
    FAIL() << "accepted malformed JSON";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": invalid JSON", 0), 0u) << e.what();
  }
  EXPECT_THROW(LoadConfig(::testing::TempDir() + "/does_not_exist.json"), InputError);
}

TEST(Config, EveryShippedConfigValidates) {
  int n = 0;
  for (const auto& entry : std::filesystem::directory_iterator(SAA_SOURCE_DIR "/configs")) {
    if (entry.path().extension() != ".json") continue;
    std::ifstream f(entry.path());
    const nlohmann::json j = nlohmann::json::parse(f);
    if (j.contains("campaign") || j.contains("sweep")) continue;  // campaigns and sweeps: the sampler's and saa validate's tests
    SCOPED_TRACE(entry.path().string());
    EXPECT_NO_THROW(LoadConfig(entry.path().string()));
    ++n;
  }
  EXPECT_GE(n, 1);
}

TEST(Config, PaperConfigIsTheBuiltInDefault) {
  EXPECT_EQ(LoadConfig(SAA_SOURCE_DIR "/configs/paper_two_objects.json"), Config{});
}

TEST(Config, EditDistance) {
  EXPECT_EQ(EditDistance("", "abc"), 3u);
  EXPECT_EQ(EditDistance("kitten", "sitting"), 3u);
  EXPECT_EQ(EditDistance("gamma4_m", "gamma4_m"), 0u);
}

}  // namespace
}  // namespace saa::engine
