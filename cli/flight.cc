// The commands about one flight or one avoider: saa replay, saa report (a report's page, with
// its worst encounters flown again) and saa check-avoider.

#include "pages/flight.h"

#include <chrono>
#include <filesystem>

#include "avoiders/avoider.h"
#include "avoiders/conformance.h"
#include "avoiders/plugins.h"
#include "cli/cli.h"
#include "pages/report_page.h"
#include "reports/replay.h"
#include "runner/campaign.h"
#include "runner/output_file.h"
#include "runner/versions.h"

namespace saa::cli {
namespace {

struct ReplayArgs {
  std::string config, trace, json;
  Overrides overrides;
  FigureArgs figures;
};

// The replay's page: the encounter's figures, written to --html and --figures. False when a
// signal stopped the figures' export.
[[nodiscard]] bool DrawReplay(const ReplayArgs& a, const engine::Config& config, const pages::Flight& flight,
                              runner::OutputFile* html, const pages::ExportOptions& export_options,
                              std::chrono::steady_clock::time_point t0) {
  pages::Page page("saa replay: " + (a.config.empty() ? std::string("the paper's Section VI scenario") : a.config),
                   "avoider " + pages::Escape(config.avoider.name) + ", " +
                       pages::Escape(std::string(engine::ToString(config.perception.mode))) + " perception, " +
                       std::to_string(config.scenario.objects.size()) + " object(s), " + pages::Num(config.scenario.duration_s) +
                       " s");
  page.AddData(pages::FlightDatasets(flight, "replay"));
  page.Add(pages::FlightSection(flight, "replay", "The encounter", ""));
  if (html) {
    const std::string text = page.Html();
    html->Write(text);
    html->Commit();
    Out(Format("page: %s (%.0f KB, %zu samples, %.2f s)\n", a.figures.html.c_str(), static_cast<double>(text.size()) / 1e3,
               flight.samples.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
  }
  return WriteFigures(page, a.figures, export_options);
}

int Replay(const ReplayArgs& a) {
  CheckDistinctOutputs({{"--trace", a.trace}, {"--json", a.json}, {"--html", a.figures.html}});
  const engine::Config config = Load(a.config, a.overrides);
  const pages::ExportOptions export_options = CheckFigureArgs(a.figures);
  // Outputs are opened before the flight: an unwritable destination fails first.
  std::unique_ptr<runner::OutputFile> trace_file, json_file, html_file;
  if (!a.trace.empty()) trace_file = std::make_unique<runner::OutputFile>(a.trace);
  if (!a.json.empty()) json_file = std::make_unique<runner::OutputFile>(a.json);
  if (!a.figures.html.empty()) html_file = std::make_unique<runner::OutputFile>(a.figures.html);
  Out(Format("config: %s\n", a.config.empty() ? "built-in default (the paper's Section VI scenario)" : a.config.c_str()));
  reports::TraceRecorder trace(config);
  const bool drawn = html_file || !a.figures.dir.empty();
  const auto t0 = std::chrono::steady_clock::now();
  // One flight: the page's recorder (when drawn) and the trace observe the same steps.
  pages::Flight flight;
  if (drawn) {
    flight = pages::FlyAndRecord(config, config.sim.trace_rate_hz, [&](const engine::Simulation& sim) {
      if (trace_file) trace.Observe(sim);
    });
  } else {
    flight.metrics = reports::RunReplay(config, a.trace.empty() ? nullptr : &trace);
  }
  Out(reports::ReplaySummaryText(config, flight.metrics));
  if (drawn && !DrawReplay(a, config, flight, html_file.get(), export_options, t0)) return ExitForSignal();
  if (trace_file) {
    trace_file->Write(trace.csv());
    trace_file->Commit();
    Out(Format("trace: %s (%zu rows)\n", a.trace.c_str(), trace.rows()));
  }
  if (json_file) {
    json_file->Write(reports::ReplaySummaryJson(config, flight.metrics).dump(2) + "\n");
    json_file->Commit();
    Out(Format("summary: %s\n", a.json.c_str()));
  }
  return 0;
}

struct ReportArgs {
  std::string path;
  FigureArgs figures;
  pages::ReportPageOptions options;
};

int Report(ReportArgs a) {
  if (a.figures.html.empty() && a.figures.dir.empty())
    throw engine::InputError("saa report: give --html FILE, --figures DIR or both");
  const pages::ExportOptions export_options = CheckFigureArgs(a.figures);
  a.options.source = a.path;
  const reports::AnyDocument report = pages::ReadPageInput(a.path);
  if (!a.figures.html.empty() && std::filesystem::exists(a.figures.html) && std::filesystem::equivalent(a.figures.html, a.path)) {
    throw engine::InputError("--html " + a.figures.html + ": is the report itself");
  }
  std::unique_ptr<runner::OutputFile> html_file;
  if (!a.figures.html.empty()) html_file = std::make_unique<runner::OutputFile>(a.figures.html);
  const auto t0 = std::chrono::steady_clock::now();
  const pages::Page page = pages::ReportPage(report, a.options);
  if (html_file) {
    const std::string html = page.Html();
    html_file->Write(html);
    html_file->Commit();
    Out(Format("page: %s (%.0f KB, %.2f s)\n", a.figures.html.c_str(), static_cast<double>(html.size()) / 1e3,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
  }
  if (!WriteFigures(page, a.figures, export_options)) return ExitForSignal();
  return 0;
}

// The contract, one line per property; exit 1 on any failure.
int CheckAvoider(const std::string& name, const std::string& config_path, const std::string& json_path) {
  const engine::Config config = config_path.empty() ? engine::Config{} : engine::LoadConfig(config_path);
  if (!avoiders::FindAvoider(name)) {
    throw engine::ConfigError("check-avoider " + name + ": unknown avoider; registered: " + AvoiderNamesText() +
                              " (load a plugin's with --plugin LIB.so)");
  }
  engine::Config named = config;  // its section checked before any work, errors naming the file
  named.avoider.name = name;
  avoiders::ValidateAvoiderConfig(named, config_path.empty() ? "built-in default" : config_path);
  std::unique_ptr<runner::OutputFile> json_file;
  if (!json_path.empty()) json_file = std::make_unique<runner::OutputFile>(json_path);  // before any work
  const avoiders::PluginInfo* plugin = avoiders::PluginOfAvoider(name);
  Out(Format(
      "check-avoider: %s (%s)\n", name.c_str(),
      plugin ? Format("plugin \"%s\", %s, sha256 %s", plugin->name.c_str(), plugin->path.c_str(), plugin->sha256.c_str()).c_str()
             : "built in"));
  const avoiders::Conformance c = avoiders::CheckAvoider(name, config);
  int failed = 0;
  nlohmann::ordered_json properties = nlohmann::ordered_json::array();
  for (const avoiders::PropertyVerdict& p : c.properties) {
    failed += !p.pass;
    Out(Format("  %s  %-15s %s: %s\n", p.pass ? "PASS" : "FAIL", p.property.c_str(), p.claim.c_str(), p.detail.c_str()));
    properties.push_back({{"property", p.property}, {"claim", p.claim}, {"pass", p.pass}, {"detail", p.detail}});
  }
  if (failed == 0) {
    Out(Format("check-avoider: %s passes all %zu properties\n", name.c_str(), c.properties.size()));
  } else {
    Out(Format("check-avoider: %s FAILS %d of %zu properties\n", name.c_str(), failed, c.properties.size()));
  }
  if (json_file) {
    nlohmann::ordered_json j = {{"schema", "saa.check_avoider"},
                                {"version", 1},
                                {"tool_version", runner::ToolVersion()},
                                {"avoider", name},
                                {"passed", failed == 0},
                                {"properties", properties}};
    j["plugins"] = runner::PluginsJson({name});
    json_file->Write(j.dump(2) + "\n");
    json_file->Commit();
  }
  return failed == 0 ? 0 : kExitVerdict;
}

}  // namespace

Command AddReplay(CLI::App& app) {
  auto a = std::make_shared<ReplayArgs>();
  CLI::App* sub = app.add_subcommand("replay", "Simulate one scenario and summarise it");
  sub->add_option("CONFIG", a->config, "Scenario config (JSON); default: the built-in paper scenario")->check(CLI::ExistingFile);
  sub->add_option("--trace", a->trace, "Write a CSV trace of the flight here");
  sub->add_option("--json", a->json, "Write the JSON summary here");
  sub->add_option("--avoider", a->overrides.avoider,
                  "Avoider flying in AVOID (" + AvoiderNamesText() + "; default: the config's, none in the built-in scenario)");
  sub->add_option("--perception", a->overrides.perception,
                  "lidar or ground_truth (default: the config's; lidar in the built-in ones)")
      ->check(CLI::IsMember({"lidar", "ground_truth"}));
  AddFigureOptions(sub, a->figures);
  return {sub, [a] { return Replay(*a); }};
}

Command AddReport(CLI::App& app) {
  auto a = std::make_shared<ReportArgs>();
  CLI::App* sub = app.add_subcommand("report", "Draw a campaign, estimate or falsification report as a page (and figures)");
  sub->add_option("REPORT", a->path, "Campaign (saa.report), estimate (saa.estimate) or falsification (saa.falsify) report")
      ->required()
      ->check(CLI::ExistingFile);
  AddFigureOptions(sub, a->figures);
  sub->add_option("--records", a->options.records_path, "The campaign's --records file: rank every encounter by min R_d")
      ->check(CLI::ExistingFile);
  sub->add_option("--replays", a->options.replays,
                  "Worst encounters (of each avoider in a campaign) flown again and drawn (default 2)")
      ->check(CLI::Range(0, 100));
  sub->add_option("--list", a->options.listed, "Worst encounters listed per avoider (default 10)")->check(CLI::Range(0, 10000));
  return {sub, [a] { return Report(*a); }};
}

Command AddCheckAvoider(CLI::App& app) {
  struct Args {
    std::string name, config, json;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand("check-avoider", "Check an avoider against the avoider contract; exit 1 on any failure");
  sub->add_option("NAME", a->name, "Registered avoider (a plugin's: with --plugin LIB.so)")->required();
  sub->add_option("CONFIG", a->config, "Config whose /avoider/NAME section sets it up; default: its defaults")
      ->check(CLI::ExistingFile);
  sub->add_option("--json", a->json, "Also write the verdicts here (JSON, written atomically)");
  Command c{sub, [a] { return CheckAvoider(a->name, a->config, a->json); }};
  c.exits = "0 when every property holds, 1 when any fails";
  return c;
}

}  // namespace saa::cli
