// libFuzzer target: the config loader, from bytes to a validated Config, CampaignConfig or
// SweepConfig. Any input may be rejected, but only with engine::InputError; an accepted config
// must round-trip through its JSON and sample an encounter without failing, and every point of
// an accepted sweep must be a campaign that round-trips.

#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "avoiders/avoider.h"
#include "engine/config.h"
#include "sampler/sampler.h"
#include "sampler/sweep.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    nlohmann::json j = saa::engine::ParseJsonStrictly(text, "fuzz.json");
    if (j.is_object() && j.contains("sweep")) {
      // On the built-in campaign: a base campaign's path would have the fuzzer read files.
      if (j["sweep"].is_object()) j["sweep"].erase("campaign");
      const saa::sampler::SweepConfig s = saa::sampler::SweepFromJson(j, "fuzz.json", {}, saa::avoiders::AvoiderDefaults());
      if (s.points.empty()) std::abort();
      for (std::size_t i = 0; i < s.points.size(); ++i) {
        const nlohmann::json point = nlohmann::json::parse(saa::sampler::PointCampaignJson(s, i).dump());
        if (!(saa::sampler::CampaignFromJson(point, "point") == s.points[i].campaign)) std::abort();
      }
      (void)saa::sampler::SweepToJson(s).dump();
    } else if (j.is_object() && j.contains("campaign")) {
      const saa::sampler::CampaignConfig c = saa::sampler::CampaignFromJson(j, "fuzz.json");
      for (const std::string& name : c.avoiders) {
        saa::engine::Config probe = c.base;
        probe.avoider.name = name;
        saa::avoiders::ValidateAvoiderConfig(probe, "fuzz.json");
      }
      if (!(saa::sampler::CampaignFromJson(nlohmann::json::parse(saa::sampler::CampaignToJson(c).dump()), "again") == c))
        std::abort();
      const saa::engine::Config e = saa::sampler::SampleEncounter(c, c.first);
      if (!(saa::engine::ConfigFromJson(nlohmann::json::parse(saa::engine::ConfigToJson(e).dump()), "sampled") == e))
        std::abort();
    } else {
      const saa::engine::Config c = saa::engine::ConfigFromJson(j, "fuzz.json");
      saa::avoiders::ValidateAvoiderConfig(c, "fuzz.json");
      if (!(saa::engine::ConfigFromJson(nlohmann::json::parse(saa::engine::ConfigToJson(c).dump()), "again") == c)) std::abort();
    }
  } catch (const saa::engine::InputError&) {
    // A clear rejection: what bad input should get.
  }
  return 0;
}
