// saa: the command-line front end. Parses arguments, loads configs, calls the library.
// Exit codes: 0 success, 1 a run-time failure (e.g. a file that cannot be written),
// 2 bad input (usage or config) detected before any work.

#include <cstdio>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "avoiders/avoider.h"
#include "engine/config.h"
#include "reports/atomic_file.h"
#include "reports/replay.h"

namespace {

constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

// The config as every command sees it: the file (or the built-in default), command-line
// overrides, then the avoider sections validated, all before any work.
struct Overrides {
  std::string avoider, perception;
};

saa::engine::Config Load(const std::string& path, const Overrides& o) {
  saa::engine::Config c = path.empty() ? saa::engine::Config{} : saa::engine::LoadConfig(path);
  const std::string source = path.empty() ? "built-in default" : path;
  if (!o.avoider.empty()) c.avoider.name = o.avoider;
  if (o.perception == "lidar") c.perception.mode = saa::engine::PerceptionMode::kLidar;
  if (o.perception == "ground_truth") c.perception.mode = saa::engine::PerceptionMode::kGroundTruth;
  saa::avoiders::ValidateAvoiderConfig(c, o.avoider.empty() ? source : source + " with --avoider " + o.avoider);
  return c;
}

int Replay(const std::string& config_path, const Overrides& overrides, const std::string& trace_path,
           const std::string& json_path) {
  const saa::engine::Config config = Load(config_path, overrides);
  std::printf("config: %s\n", config_path.empty() ? "built-in default (the paper's Section VI scenario)"
                                                  : config_path.c_str());
  saa::reports::TraceRecorder trace(config);
  const saa::engine::RunMetrics m = saa::reports::RunReplay(config, trace_path.empty() ? nullptr : &trace);
  std::fputs(saa::reports::ReplaySummaryText(config, m).c_str(), stdout);
  if (!trace_path.empty()) {
    saa::reports::WriteFileAtomically(trace_path, trace.csv());
    std::printf("trace: %s (%zu rows)\n", trace_path.c_str(), trace.rows());
  }
  if (!json_path.empty()) {
    saa::reports::WriteFileAtomically(json_path, saa::reports::ReplaySummaryJson(config, m).dump(2) + "\n");
    std::printf("summary: %s\n", json_path.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"saa " + saa::reports::ToolVersion() +
               ": how safe is a sense-and-avoid system? Simulates a piloted quadrotor's encounters."};
  app.require_subcommand(1);
  app.set_version_flag("--version", saa::reports::ToolVersion());

  std::string config_path, trace_path, json_path;
  CLI::App* replay = app.add_subcommand("replay", "Simulate one scenario and summarise it");
  replay->add_option("CONFIG", config_path, "Scenario config (JSON); default: the built-in paper scenario")
      ->check(CLI::ExistingFile);
  replay->add_option("--trace", trace_path, "Write a CSV trace of the flight here");
  replay->add_option("--json", json_path, "Write the JSON summary here");
  Overrides overrides;
  std::string avoider_names;
  for (const std::string& n : saa::avoiders::AvoiderNames()) avoider_names += (avoider_names.empty() ? "" : ", ") + n;
  replay->add_option("--avoider", overrides.avoider, "Avoider flying in AVOID (" + avoider_names + ")");
  replay->add_option("--perception", overrides.perception, "lidar or ground_truth")
      ->check(CLI::IsMember({"lidar", "ground_truth"}));

  std::string validate_path;
  CLI::App* validate = app.add_subcommand("validate", "Check a config file; exit 2 if it breaks a rule");
  validate->add_option("FILE", validate_path, "Config to check")->required();

  CLI::App* defaults = app.add_subcommand("defaults", "Print the complete default config as JSON");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }

  try {
    if (*replay) return Replay(config_path, overrides, trace_path, json_path);
    if (*validate) {
      const saa::engine::Config c = Load(validate_path, {});
      std::printf("%s: ok (%zu object(s), %.3g s, attitude frame %s)\n", validate_path.c_str(),
                  c.scenario.objects.size(), c.scenario.duration_s,
                  std::string(saa::engine::ToString(c.control.attitude_frame)).c_str());
      return 0;
    }
    if (*defaults) {
      nlohmann::ordered_json j = saa::engine::ConfigToJson(saa::engine::Config{});
      const nlohmann::ordered_json sections = saa::avoiders::AvoiderDefaults();  // outlives the loop
      for (const auto& [name, section] : sections.items()) j["avoider"][name] = section;
      std::cout << j.dump(2) << '\n';
      return 0;
    }
  } catch (const saa::engine::ConfigError& e) {
    std::fprintf(stderr, "saa: config error: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "saa: error: %s\n", e.what());
    return kExitFailure;
  }
  return kExitBadInput;
}
