// The commands about configs: saa validate and saa defaults.

#include <omp.h>

#include <cmath>

#include "avoiders/avoider.h"
#include "cli/cli.h"
#include "engine/json_input.h"
#include "reports/config_doc.h"

namespace saa::cli {
namespace {

// One rough line on what a config will cost, for saa validate: the quantities that drive it
// and a time from the throughput measured on the reference machine (2-core VM, 2026-12-15):
// about 3 500x real time per core at dt = 1 ms for the cheap avoiders with LIDAR, both threads
// busy (the default campaign's 150 000 simulated seconds in 22.5 s on 2 threads), and about 1.2 s
// of Ipopt per 30 s encounter for mpc (1.0-1.5 s).
std::string CostLine(const engine::Config& c, const std::vector<std::string>& avoiders, std::uint64_t encounters) {
  const double steps = c.scenario.duration_s / c.sim.dt_s;
  const engine::LidarConfig& l = c.perception.lidar;
  const double beams = std::floor(l.fov_deg / l.resolution_deg) + 1, scans = c.scenario.duration_s * l.rate_hz;
  const double slowdown = 1e-3 / c.sim.dt_s;  // the work per simulated second grows with 1/dt
  double core_s = 0.0;
  for (const std::string& a : avoiders) {
    const double real_time_factor = a == "mpc" ? 25.0 : 3500.0;
    core_s += static_cast<double>(encounters) * c.scenario.duration_s * slowdown / real_time_factor;
  }
  const bool lidar = c.perception.mode == engine::PerceptionMode::kLidar;
  return Format(
      "cost: %llu encounter(s) x %zu avoider(s) x %.0f steps of %g ms%s; roughly %.3g core-s (%.3g s on %d thread(s))\n",
      static_cast<unsigned long long>(encounters), avoiders.size(), steps, c.sim.dt_s * 1e3,
      lidar ? Format(", %.0f LIDAR scans of %.0f beams each", scans, beams).c_str() : ", ground-truth perception", core_s,
      core_s / std::max(1, omp_get_max_threads()), std::max(1, omp_get_max_threads()));
}

int Validate(const std::string& path) {
  // A campaign file has a "campaign" section, a sweep file a "sweep"; anything else is a
  // scenario config.
  const nlohmann::json probe = engine::ReadConfigJson(path);
  if (probe.is_object() && probe.contains("sweep")) {
    const sampler::SweepConfig s = runner::ResolveSweep(probe, path);
    const sampler::CampaignConfig& cc = s.points.front().campaign;
    engine::Config typical = cc.base;
    typical.scenario.duration_s = cc.distribution.duration_s;
    Out(Format("%s: ok (sweep of %zu points, %llu encounters each, %zu avoider(s))\n", path.c_str(), s.points.size(),
               static_cast<unsigned long long>(cc.encounters), cc.avoiders.size()) +
        CostLine(typical, cc.avoiders, cc.encounters * s.points.size()));
    return 0;
  }
  if (probe.is_object() && probe.contains("campaign")) {
    CampaignArgs va;
    va.config = path;
    const sampler::CampaignConfig cc = LoadCampaign(va);
    engine::Config typical = cc.base;
    typical.scenario.duration_s = cc.distribution.duration_s;
    Out(Format("%s: ok (campaign of %llu encounters, %zu avoider(s))\n", path.c_str(),
               static_cast<unsigned long long>(cc.encounters), cc.avoiders.size()) +
        CostLine(typical, cc.avoiders, cc.encounters));
    return 0;
  }
  const engine::Config c = Load(path, {});
  Out(Format("%s: ok (%zu object(s), %.3g s, attitude frame %s)\n", path.c_str(), c.scenario.objects.size(),
             c.scenario.duration_s, std::string(engine::ToString(c.control.attitude_frame)).c_str()) +
      CostLine(c, {c.avoider.name}, 1));
  return 0;
}

int Defaults(bool markdown, bool schema) {
  if (markdown) {
    Out(reports::ConfigReferenceMarkdown());
  } else if (schema) {
    Out(reports::ConfigSchema().dump(2) + "\n");
  } else {
    nlohmann::ordered_json j = engine::ConfigToJson(engine::Config{});
    const nlohmann::ordered_json sections = avoiders::AvoiderDefaults();  // outlives the loop
    for (const auto& [name, section] : sections.items()) j["avoider"][name] = section;
    Out(j.dump(2) + "\n");
  }
  return 0;
}

}  // namespace

Command AddValidate(CLI::App& app) {
  auto path = std::make_shared<std::string>();
  CLI::App* sub = app.add_subcommand("validate", "Check a config file; exit 2 if it breaks a rule");
  sub->add_option("FILE", *path, "Config to check")->required();
  return {sub, [path] { return Validate(*path); }};
}

Command AddDefaults(CLI::App& app) {
  auto flags = std::make_shared<std::pair<bool, bool>>(false, false);
  CLI::App* sub = app.add_subcommand("defaults", "Print the complete default config as JSON");
  sub->add_flag("--markdown", flags->first, "Print the config reference (docs/config.md) instead");
  sub->add_flag("--schema", flags->second, "Print the config's JSON Schema (docs/schemas/config.schema.json) instead")
      ->excludes("--markdown");
  return {sub, [flags] { return Defaults(flags->first, flags->second); }};
}

}  // namespace saa::cli
