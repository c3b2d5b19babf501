#include "reports/config_doc.h"

#include <gtest/gtest.h>

#include <set>

#include "avoiders/avoider.h"
#include "sampler/sampler.h"

namespace saa::reports {
namespace {

// Every leaf pointer of a document, array elements as "*".
void Leaves(const nlohmann::ordered_json& j, const std::string& at, std::set<std::string>& out) {
  if (j.is_object() && !j.empty()) {
    for (const auto& [k, v] : j.items()) Leaves(v, at + "/" + k, out);
  } else if (j.is_array() && !j.empty() && j[0].is_object()) {
    Leaves(j[0], at + "/*", out);
  } else {
    out.insert(at);
  }
}

TEST(ConfigDoc, EveryKeyOfTheCompleteDefaultsIsDocumentedWithAMeaning) {
  nlohmann::ordered_json all = sampler::CampaignToJson(sampler::DefaultCampaign());
  const nlohmann::ordered_json sections = avoiders::AvoiderDefaults();  // outlives the loop
  for (const auto& [name, section] : sections.items()) all["avoider"][name] = section;
  std::set<std::string> leaves;
  Leaves(all, "", leaves);
  std::set<std::string> documented;
  for (const auto& k : ConfigKeys()) {
    documented.insert(k.pointer);
    EXPECT_FALSE(k.doc.empty()) << k.pointer << " has no meaning";
    EXPECT_FALSE(k.type.empty()) << k.pointer;
  }
  for (const std::string& leaf : leaves) EXPECT_TRUE(documented.count(leaf)) << leaf << " is missing from the reference";
  EXPECT_GT(leaves.size(), 140u);
  // The schedule pilot's steps and the objects' fields, only reachable inside arrays, are there.
  for (const char* p : {"/scenario/pilot/steps/*/t_s", "/scenario/objects/*/radius_m", "/campaign/distribution/pilot/careless",
                        "/avoider/mpc/horizon_steps"}) {
    EXPECT_TRUE(documented.count(p)) << p;
  }
}

TEST(ConfigDoc, DefaultsAndRulesAreTheReadersOwn) {
  for (const auto& k : ConfigKeys()) {
    if (k.pointer == "/sim/dt_s") {
      EXPECT_EQ(k.default_value, 1e-3);
      EXPECT_EQ(k.rule.Describe(), "must be in [1e-05, 0.1)");
    }
    if (k.pointer == "/perception/mode") {
      EXPECT_EQ(k.default_value, "lidar");
      EXPECT_EQ(k.choices, (std::vector<std::string>{"lidar", "ground_truth"}));
    }
    if (k.pointer == "/avoider/name") {
      EXPECT_EQ(k.choices, avoiders::AvoiderNames());
    }
  }
  // Reading the probes must not change a default: the reference's defaults are saa defaults'.
  const std::string md = ConfigReferenceMarkdown();
  EXPECT_NE(md.find("| `dt_s` | number | 0.001 | s | in [1e-05, 0.1) |"), std::string::npos);
  EXPECT_NE(md.find("| `objects` | array of objects | 2 (see `saa defaults`) |"), std::string::npos);
  EXPECT_NE(md.find("## `scenario.objects.*`"), std::string::npos);
}

TEST(ConfigDoc, UnitsComeFromTheKeyNames) {
  EXPECT_EQ(UnitOf("dt_s"), "s");
  EXPECT_EQ(UnitOf("r_max_mps"), "m/s");
  EXPECT_EQ(UnitOf("acceleration_mps2"), "m/s²");
  EXPECT_EQ(UnitOf("turn_rate_deg_s"), "deg/s");
  EXPECT_EQ(UnitOf("process_noise_psd_m2ps3"), "m²/s³");
  EXPECT_EQ(UnitOf("inertia_x_kgm2"), "kg m²");
  EXPECT_EQ(UnitOf("gamma4_m"), "m");
  EXPECT_EQ(UnitOf("eta"), "");
  EXPECT_EQ(UnitOf("confirm_hits"), "");
}

}  // namespace
}  // namespace saa::reports
