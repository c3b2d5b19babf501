// The commands about one flight or one avoider: saa replay, saa report (a report's page, with
// its worst encounters flown again) and saa check-avoider.

#include "pages/flight.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>

#include "avoiders/avoider.h"
#include "avoiders/conformance.h"
#include "avoiders/plugins.h"
#include "cli/cli.h"
#include "pages/report_page.h"
#include "pages/sweep_page.h"
#include "reports/replay.h"
#include "reports/sweep.h"
#include "reports/verdict.h"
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
  // A sweep's report has a page of its own; every other kind is read and checked as a report.
  const nlohmann::json doc = engine::ReadJsonFile(a.path, engine::kReportLimits);
  const bool sweep = reports::IsSweepDocument(doc);
  std::optional<reports::AnyDocument> report;
  if (!sweep) report = pages::ReadPageInput(a.path);
  if (!a.figures.html.empty() && std::filesystem::exists(a.figures.html) && std::filesystem::equivalent(a.figures.html, a.path)) {
    throw engine::InputError("--html " + a.figures.html + ": is the report itself");
  }
  std::unique_ptr<runner::OutputFile> html_file;
  if (!a.figures.html.empty()) html_file = std::make_unique<runner::OutputFile>(a.figures.html);
  const auto t0 = std::chrono::steady_clock::now();
  const pages::Page page = sweep ? pages::SweepPage(doc, a.path) : pages::ReportPage(*report, a.options);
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

struct CheckArgs {
  std::string name, config, json, case_file, case_dir, feed, outputs;
  std::uint64_t seed = 1;
  int cases = 1000;
};

// A case or the second process's lists and outputs: up to 256 MB, for long sequences.
nlohmann::ordered_json ReadJson(const std::string& path) {
  engine::JsonLimits limits;
  limits.max_bytes = std::size_t{256} << 20;
  return engine::ReadJsonFile(path, limits);
}

// `saa check-avoider` as a fresh process fed `lists` (OutputsOf): the other side of the
// deterministic property's comparison across process states.
nlohmann::ordered_json OutputsInAnotherProcess(const CheckArgs& a, const nlohmann::ordered_json& lists) {
  const std::filesystem::path dir = [] {
    const char* t = std::getenv("TMPDIR");
    std::string pattern = std::string(t && *t ? t : "/tmp") + "/saa-check-child-XXXXXX";
    if (!mkdtemp(pattern.data()))
      throw runner::OutputError(pattern + ": cannot make a temporary directory: " + std::strerror(errno));
    return std::filesystem::path(pattern);
  }();
  struct Cleanup {
    std::filesystem::path dir;
    ~Cleanup() {
      std::error_code ec;
      std::filesystem::remove_all(dir, ec);
    }
  } cleanup{dir};
  const std::string in = (dir / "feed.json").string(), out = (dir / "outputs.json").string(), err = (dir / "stderr").string();
  {
    runner::OutputFile f(in);
    f.Write(lists.dump());
    f.Commit();
  }
  std::vector<std::string> args = {"saa", "check-avoider", a.name};
  if (!a.config.empty()) args.push_back(a.config);
  for (const avoiders::PluginInfo& p : avoiders::LoadedPlugins()) args.insert(args.end(), {"--plugin", p.path});
  args.insert(args.end(), {"--feed", in, "--outputs", out});
  std::vector<char*> argv;
  for (std::string& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, "/proc/self/exe", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0)
    throw runner::OutputError(std::string("check-avoider: cannot start a second process: ") + std::strerror(spawned));
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    std::string why;
    try {
      why = engine::ReadTextFile(err, 1 << 16, "the second process's errors");
    } catch (const engine::InputError&) {
    }
    throw runner::OutputError(
        "check-avoider: the second process failed (" +
        (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status)) : "signal " + std::to_string(WTERMSIG(status))) + ")" +
        (why.empty() ? "" : ": " + why));
  }
  return ReadJson(out);
}

engine::Config CheckedConfig(const CheckArgs& a) {
  return reports::CheckAvoiderConfig(a.config.empty() ? engine::Config{} : engine::LoadConfig(a.config),
                                     a.config.empty() ? "built-in default" : a.config, a.name);
}

// The command that replays a counterexample.
std::string ReplayCommandFor(const CheckArgs& a, const std::string& file) {
  std::string c = "saa check-avoider " + a.name;
  if (!a.config.empty()) c += " " + a.config;
  for (const avoiders::PluginInfo& p : avoiders::LoadedPlugins()) c += " --plugin " + p.path;
  return c + " --case " + file;
}

// The contract, one line per property; exit 1 on any failure.
int CheckAvoider(const CheckArgs& a) {
  const engine::Config config = CheckedConfig(a);
  if (!a.feed.empty()) {  // the second process of a check: outputs only
    runner::OutputFile f(a.outputs);
    f.Write(avoiders::OutputsOf(a.name, config, ReadJson(a.feed)).dump() + "\n");
    f.Commit();
    return 0;
  }
  if (!a.case_file.empty() && (!a.json.empty() || !a.case_dir.empty())) {
    throw engine::InputError("--case replays one counterexample and prints its verdict: --json and --case-dir are for a whole check");
  }
  std::unique_ptr<runner::OutputFile> json_file;
  if (!a.json.empty()) json_file = std::make_unique<runner::OutputFile>(a.json);  // before any work
  if (!a.case_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.case_dir, ec);
    if (ec || !std::filesystem::is_directory(a.case_dir)) {
      throw runner::OutputError("--case-dir " + a.case_dir + ": cannot make the directory" + (ec ? ": " + ec.message() : ""));
    }
  }
  const avoiders::PluginInfo* plugin = avoiders::PluginOfAvoider(a.name);
  const std::string origin =
      plugin ? Format("plugin \"%s\", %s, sha256 %s", plugin->name.c_str(), plugin->path.c_str(), plugin->sha256.c_str())
             : "built in";
  if (!a.case_file.empty()) {  // one counterexample, again
    const nlohmann::ordered_json c = ReadJson(a.case_file);
    const avoiders::PropertyVerdict v = avoiders::ReplayCase(a.name, config, c, a.case_file);
    Out(Format("check-avoider: %s (%s), the %s counterexample %s\n", a.name.c_str(), origin.c_str(), v.property.c_str(),
               a.case_file.c_str()));
    Out(Format("  %s  %-15s %s: %s\n", v.pass ? "PASS" : "FAIL", v.property.c_str(), v.claim.c_str(), v.detail.c_str()));
    return v.pass ? 0 : kExitVerdict;
  }
  Out(Format("check-avoider: %s (%s), seed %llu, %d cases\n", a.name.c_str(), origin.c_str(),
             static_cast<unsigned long long>(a.seed), a.cases));
  avoiders::CheckOptions options;
  options.seed = a.seed;
  options.cases = a.cases;
  options.other_process = [&a](const nlohmann::ordered_json& lists) { return OutputsInAnotherProcess(a, lists); };
  const avoiders::Conformance c = avoiders::CheckAvoider(a.name, config, options);
  nlohmann::ordered_json doc = reports::CheckAvoiderJson(c, a.cases);
  int failed = 0;
  std::string dir = a.case_dir;
  for (std::size_t i = 0; i < c.properties.size(); ++i) {
    const avoiders::PropertyVerdict& p = c.properties[i];
    failed += !p.pass;
    Out(Format("  %s  %-15s %s: %s\n", p.pass ? "PASS" : "FAIL", p.property.c_str(), p.claim.c_str(), p.detail.c_str()));
    if (p.counterexample.is_null()) continue;
    if (dir.empty()) {
      const char* t = std::getenv("TMPDIR");
      std::string pattern = std::string(t && *t ? t : "/tmp") + "/saa-check-XXXXXX";
      if (!mkdtemp(pattern.data())) throw runner::OutputError(pattern + ": cannot make a directory: " + std::strerror(errno));
      dir = pattern;
    }
    const std::string file = (std::filesystem::path(dir) / (a.name + "." + p.property + ".json")).string();
    runner::OutputFile f(file);
    const std::string text = avoiders::CounterexampleText(p.counterexample);
    f.Write(text);
    f.Commit();
    const std::string command = ReplayCommandFor(a, file);
    std::string indented;
    std::istringstream lines(text);
    for (std::string l; std::getline(lines, l);) indented += "        " + l + "\n";
    Out(Format("        counterexample (%s):\n%s        reproduce: %s\n", file.c_str(), indented.c_str(), command.c_str()));
    doc["properties"][i]["counterexample"] = file;  // the command's document names the case's file
    doc["properties"][i]["reproduce"] = command;
  }
  if (failed == 0) {
    Out(Format("check-avoider: %s passes all %zu properties\n", a.name.c_str(), c.properties.size()));
  } else {
    Out(Format("check-avoider: %s FAILS %d of %zu properties\n", a.name.c_str(), failed, c.properties.size()));
  }
  if (json_file) {
    json_file->Write(doc.dump(2) + "\n");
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
  CLI::App* sub =
      app.add_subcommand("report", "Draw a campaign, sweep, estimate or falsification report as a page (and figures)");
  sub->add_option("REPORT", a->path,
                  "Campaign (saa.report), sweep (saa.sweep), estimate (saa.estimate) or falsification (saa.falsify) report")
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
  auto a = std::make_shared<CheckArgs>();
  CLI::App* sub = app.add_subcommand("check-avoider", "Check an avoider against the avoider contract; exit 1 on any failure");
  sub->add_option("NAME", a->name, "Registered avoider (a plugin's: with --plugin LIB.so)")->required();
  sub->add_option("CONFIG", a->config, "Config whose /avoider/NAME section sets it up; default: its defaults")
      ->check(CLI::ExistingFile);
  sub->add_option("--json", a->json, "Also write the verdicts here (JSON, written atomically)");
  sub->add_option("--seed", a->seed, "Seed of the random inputs and sequences (default 1): the same seed, the same verdicts");
  sub->add_option("--cases", a->cases, "Random inputs per property; the stateful properties fly cases / 50 trials (default 1000)")
      ->check(CLI::Range(1, 1000000));
  sub->add_option("--case", a->case_file, "Replay one counterexample (a file a failing check wrote) instead of the whole check")
      ->check(CLI::ExistingFile);
  sub->add_option("--case-dir", a->case_dir, "Write counterexamples here (default: a new directory under $TMPDIR)");
  sub->add_option("--feed", a->feed)->group("");        // a second process of a check: feed these lists …
  sub->add_option("--outputs", a->outputs)->group("");  // … and write each call's outputs here
  Command c{sub, [a] { return CheckAvoider(*a); }};
  c.exits = "0 when every property holds (with --case: the counterexample passes), 1 when any fails";
  return c;
}

}  // namespace saa::cli
