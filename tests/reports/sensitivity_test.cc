#include "reports/sensitivity.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "reports/campaign.h"
#include "sampler/sampler.h"

namespace saa::reports {
namespace {

// A planted driver: runs fail exactly when one component's standard coordinate exceeds 1 (and a
// discrete one is irrelevant). That component must lead the ranking, shifted up and narrowed,
// and the irrelevant ones must score near zero.
TEST(Sensitivity, APlantedDriverLeadsTheRanking) {
  sampler::Layout layout;
  layout.components = {{"a", sampler::Component::Type::kContinuous, {}, {}},
                       {"driver", sampler::Component::Type::kContinuous, {}, {}},
                       {"choice", sampler::Component::Type::kDiscrete, {}, {0.5, 0.5}}};
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  SensitivityAggregate s;
  for (int run = 0; run < 20000; ++run) {
    sampler::ParameterVector x;
    x.active = {1, 1, 1};
    x.z = {normal(rng), normal(rng), std::nan("")};
    x.values = {0.0, 0.0, static_cast<double>(rng() % 2)};
    s.Add(layout, x, x.z[1] > 1.0, 1.0);
  }
  const nlohmann::ordered_json j = SensitivityJson(s);
  ASSERT_GE(j["ranking"].size(), 3u);
  EXPECT_EQ(j["ranking"][0]["component"], "driver");
  // z | z > 1 of a standard normal: mean φ(1)/(1 − Φ(1)) = 1.525, sd 0.446.
  EXPECT_NEAR(j["ranking"][0]["shift"].get<double>(), 1.525, 0.03);
  EXPECT_NEAR(j["ranking"][0]["sd_ratio"].get<double>(), 0.446, 0.02);
  EXPECT_GT(j["ranking"][0]["distance"].get<double>(), 1.0);
  for (std::size_t i = 1; i < j["ranking"].size(); ++i) EXPECT_LT(j["ranking"][i]["distance"].get<double>(), 0.01);
  // Its sums read back exactly, so a merge of parts is the whole's.
  SensitivityAggregate back = SensitivityFromJson(nlohmann::json::parse(j.dump()), "");
  EXPECT_EQ(SensitivityJson(back).dump(), j.dump());
}

// On a campaign, against the same statistics computed by hand from each encounter's x and the
// records: the report's ranking is the arithmetic it claims.
TEST(Sensitivity, ACampaignsRankingIsTheFailureConditionalMomentsOfItsRuns) {
  sampler::CampaignConfig c = sampler::DefaultCampaign();
  c.encounters = 120;
  c.avoiders = {"field"};
  RunOptions o;
  o.threads = 2;
  const CampaignResult r = RunCampaign(c, o);
  const AvoiderAggregate& a = r.avoiders[0];
  const nlohmann::ordered_json ranking = SensitivityJson(a.sensitivity)["ranking"];
  ASSERT_FALSE(ranking.empty());
  const sampler::Layout layout = sampler::ModelLayout(c.distribution);
  for (const auto& entry : ranking) {
    if (entry["kind"] != "continuous") continue;
    const int index = layout.Index(entry["component"].get<std::string>());
    ASSERT_GE(index, 0);
    double n = 0, sum = 0, sum2 = 0, nf = 0, sumf = 0, sum2f = 0;
    for (std::uint64_t k = 0; k < c.encounters; ++k) {
      const sampler::Encounter e = sampler::DrawEncounter(c, k);
      if (!e.x.active[static_cast<std::size_t>(index)]) continue;
      const double z = e.x.z[static_cast<std::size_t>(index)];
      engine::Config flown = e.config;
      flown.avoider.name = "field";
      const bool failed = runner::RunEncounter(flown, k, 0)->CountsAsCollision();
      n += 1, sum += z, sum2 += z * z;
      if (failed) nf += 1, sumf += z, sum2f += z * z;
    }
    const double ma = sum / n, mf = sumf / nf;
    const double sa = std::sqrt(sum2 / n - ma * ma), sf = std::sqrt(sum2f / nf - mf * mf);
    EXPECT_EQ(entry["runs"].get<double>(), n);
    EXPECT_EQ(entry["collisions"].get<double>(), nf);
    EXPECT_NEAR(entry["shift"].get<double>(), mf - ma, 1e-9);
    EXPECT_NEAR(entry["sd_ratio"].get<double>(), sf / sa, 1e-9);
    EXPECT_NEAR(entry["distance"].get<double>(), std::log(sa / sf) + (sf * sf + (mf - ma) * (mf - ma)) / (2 * sa * sa) - 0.5,
                1e-9);
    return;  // one component is enough: each is the same arithmetic
  }
  FAIL() << "no continuous component was ranked";
}

}  // namespace
}  // namespace saa::reports
