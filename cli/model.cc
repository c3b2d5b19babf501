// The commands that draw from a campaign's encounter model: saa estimate, saa falsify and
// saa sample.

#include <cmath>
#include <cstdio>

#include "cli/cli.h"
#include "engine/json_input.h"
#include "pages/report_page.h"
#include "reports/campaign.h"
#include "reports/estimate.h"
#include "reports/falsify.h"
#include "reports/report.h"
#include "runner/journal.h"
#include "runner/output_file.h"

namespace saa::cli {
namespace {

struct EstimateArgs {
  CampaignArgs campaign;
  std::string avoider, method = "mc", out = "saa_estimate.json";
  sampler::EstimateOptions options;
};

// The estimate's journal (rank 0 alone keeps one), read whole, every line checked, before any run.
std::unique_ptr<runner::EstimateJournal> OpenEstimateJournal(const EstimateArgs& a, const sampler::CampaignConfig& c) {
  if (a.campaign.journal.empty()) return nullptr;
  return reports::OpenEstimateJournal(a.campaign.journal, c, a.avoider, a.options, a.campaign.resume,
                                      a.campaign.allow_other_build,
                                      [](const std::string& w) { std::fprintf(stderr, "saa: warning: %s\n", w.c_str()); });
}

// An estimate cut short is not an estimate of p: no report, and what was flown is journaled.
int EstimateStopped(const runner::EstimateJournal* journal, const std::vector<std::string>& argv) {
  if (journal) {
    Out(
        Format("estimate: stopped before it finished, so no report was written; %llu runs in %llu batches are in the "
               "journal\nresume with: %s\n",
               static_cast<unsigned long long>(journal->journaled_runs()),
               static_cast<unsigned long long>(journal->journaled_batches()), ResumeCommand(argv).c_str()));
  } else {
    Out("estimate: stopped before it finished, so no report was written; add --journal FILE to make an estimate resumable\n");
  }
  return ExitForSignal();
}

void PrintEstimate(const reports::EncounterEstimate& r) {
  const sampler::Estimate& e = r.estimate;
  Out(Format("p = %.4g  95%% CI [%.4g, %.4g]  relative error %.3f%s  (%s, %llu runs, %llu failures)\n", e.p, e.ci_lo, e.ci_hi,
             e.relative_error, e.target_reached ? "" : " (target not reached)", std::string(sampler::ToString(e.method)).c_str(),
             static_cast<unsigned long long>(e.runs), static_cast<unsigned long long>(e.failures)));
  if (!e.components.empty()) {
    // Which failure modes carry the estimate.
    Out("component       weight     runs  failures  share of p     ESS\n");
    for (const sampler::EstimateComponent& k : e.components) {
      Out(Format("%-14s %7.3f %8llu %9llu %10.1f %% %7.1f\n", k.name.c_str(), k.weight, static_cast<unsigned long long>(k.runs),
                 static_cast<unsigned long long>(k.failures), 100.0 * k.failure_share, k.ess));
    }
  }
  if (!e.worst.empty()) {
    const double low = e.worst.front().score;
    Out(Format("lowest score: %s (run %llu)\n",
               std::isfinite(low) ? Format("%.3f m", low).c_str() : "a run that diverged or failed",
               static_cast<unsigned long long>(e.worst.front().run)));
  }
  const std::uint64_t flown = e.runs - std::min(e.runs, r.journaled_runs);
  Out(Format("%llu runs (%llu from the journal) in %.1f s wall: %.1f runs/s, %.0fx real time\n",
             static_cast<unsigned long long>(e.runs), static_cast<unsigned long long>(r.journaled_runs), r.wall_time_s,
             static_cast<double>(flown) / r.wall_time_s, r.flown_simulated_s / r.wall_time_s));
}

int Estimate(EstimateArgs a, const std::vector<std::string>& argv) {
  reports::CheckEstimateOptions(a.avoider, a.options);
  a.options.method = sampler::EstimateMethodFromName(a.method);
  a.campaign.avoiders = a.avoider;
  // Under mpirun every rank runs the same estimator; each batch's runs are spread over the ranks
  // and every rank gets every record, so all of them take the same next step.
  Ranks ranks("estimate");
  if (ranks.speaks()) CheckDistinctOutputs({{"--out", a.out}, {"--journal", a.campaign.journal}});
  const sampler::CampaignConfig c = LoadCampaign(a.campaign);
  a.options.seed = c.seed;  // one seed: the model's noise and the estimator's draws
  std::unique_ptr<runner::OutputFile> report;
  if (ranks.speaks()) report = std::make_unique<runner::OutputFile>(a.out);  // before any work
  const std::unique_ptr<runner::EstimateJournal> journal = ranks.speaks() ? OpenEstimateJournal(a, c) : nullptr;
  reports::EstimateRunOptions run;
  run.threads = a.campaign.Threads();
  run.executor = ranks.Executor(run.threads, nullptr);
  run.journal = journal.get();
  if (ranks.speaks()) {
    a.options.progress = [](const std::string& line) { std::fprintf(stderr, "estimate: %s\n", line.c_str()); };
    Out(
        Format("estimate: P(collision) for %s by %s, target relative error %.3g, at most %llu runs, seed %llu, %s perception, "
               "%d thread(s)%s\n",
               a.avoider.c_str(), a.method.c_str(), a.options.relative_error, static_cast<unsigned long long>(a.options.max_runs),
               static_cast<unsigned long long>(c.seed), std::string(engine::ToString(c.base.perception.mode)).c_str(),
               run.threads, ranks.active() ? Format(" per rank, %d MPI rank(s)", ranks.size()).c_str() : ""));
  }
  if (journal && journal->journaled_batches() > 0) {
    Out(Format("journal: %llu runs in %llu batches from %s\n", static_cast<unsigned long long>(journal->journaled_runs()),
               static_cast<unsigned long long>(journal->journaled_batches()), a.campaign.journal.c_str()));
  }
  // On one process the first signal stops at the next batch, the journal whole; under MPI
  // every rank quits at once (the journal is whole then too: each batch is one write).
  if (!ranks.active()) {
    run.cancel = StopFlag();
    InstallStopHandlers(Stopping::kEstimate);
  }
  reports::EncounterEstimate r;
  try {
    r = reports::EstimateCollisionRate(c, a.avoider, a.options, run);
  } catch (const reports::EstimateInterrupted&) {
    return EstimateStopped(journal.get(), argv);
  }
  if (!ranks.speaks()) return 0;
  const nlohmann::ordered_json j = reports::EstimateReportJson(c, a.avoider, a.options, r);
  for (const auto& w : j["warnings"]) std::fprintf(stderr, "saa: warning: %s\n", w.get<std::string>().c_str());
  for (const auto& n : j["notes"]) std::fprintf(stderr, "saa: note: %s\n", n.get<std::string>().c_str());
  PrintEstimate(r);
  report->Write(j.dump(2) + "\n");
  report->Commit();
  Out(Format("report: %s\n", a.out.c_str()));
  return 0;
}

struct FalsifyArgs {
  CampaignArgs campaign;
  std::string avoider, differential, method = "crs2", out = "saa_falsify.json";
  std::string html;  // the report's page; none when empty
  int replays = 2;
  reports::FalsifySearch search;
};

int Falsify(FalsifyArgs a) {
  a.search.differential = !a.differential.empty();
  a.search.avoiders = a.search.differential ? SplitCommas(a.differential) : std::vector<std::string>{a.avoider};
  reports::CheckFalsifySearch(a.search, a.avoider, a.differential);
  a.search.options.method = sampler::FalsifyMethodFromName(a.method);
  a.campaign.avoiders = JoinCommas(a.search.avoiders);
  const sampler::CampaignConfig c = LoadCampaign(a.campaign);  // validates every avoider
  a.search.options.seed = c.seed;
  a.search.threads = a.campaign.Threads();
  CheckDistinctOutputs({{"--out", a.out}, {"--html", a.html}});
  runner::OutputFile report(a.out);  // before any work
  std::unique_ptr<runner::OutputFile> html;
  if (!a.html.empty()) html = std::make_unique<runner::OutputFile>(a.html);
  Out(Format("falsify: %s %s by %s, %llu evaluations in %d instance(s), seed %llu, %d thread(s)\n",
             a.search.differential ? "differential" : "avoider", a.campaign.avoiders.c_str(), a.method.c_str(),
             static_cast<unsigned long long>(a.search.options.budget), a.search.options.starts,
             static_cast<unsigned long long>(c.seed), a.search.threads));
  const reports::EncounterFalsification r = reports::FalsifyEncounters(c, a.search);
  const nlohmann::ordered_json j = reports::FalsifyReportJson(c, a.search, r);
  int shown = 0;
  for (const auto& w : j["worst"]) {
    if (shown++ == 5) break;
    std::string scores;
    for (const auto& [name, v] : w["scores"].items()) {
      scores += Format("%s%s %s", scores.empty() ? "" : ", ", name.c_str(),
                       v.is_number() ? Format("%+.3f m", v.get<double>()).c_str() : "diverged");
    }
    Out(Format("  #%d  evaluation %llu: %s, log p %.1f\n", w["rank"].get<int>(),
               static_cast<unsigned long long>(w["run"].get<std::uint64_t>()), scores.c_str(), w["log_p"].get<double>()));
  }
  Out(Format("%llu evaluations in %.1f s wall (%.0fx real time)\n", static_cast<unsigned long long>(r.result.runs), r.wall_time_s,
             r.simulated_s / r.wall_time_s));
  report.Write(j.dump(2) + "\n");
  report.Commit();
  Out(Format("report: %s\n", a.out.c_str()));
  if (html) {  // drawn from the report as written, as saa report would draw it
    pages::ReportPageOptions o;
    o.source = a.out;
    o.replays = a.replays;
    const std::string text =
        pages::ReportPage(reports::ParseFalsifyReport(nlohmann::json::parse(j.dump()), a.out), o).Html();
    html->Write(text);
    html->Commit();
    Out(Format("page: %s (%.0f KB)\n", a.html.c_str(), static_cast<double>(text.size()) / 1e3));
  }
  return 0;
}

// Kept encounter `rank` (from 1) of a falsification or estimate report: its replayable config.
int SampleKept(const std::string& path, std::uint64_t rank) {
  if (path.empty()) throw engine::InputError("--worst: give the falsification or estimate report that kept it");
  const reports::AnyDocument report = reports::ReadAnyDocument(path, "saa sample --worst reads");
  if (std::holds_alternative<reports::CampaignReport>(report)) {
    throw engine::InputError(path +
                             ": --worst reads saa.falsify and saa.estimate reports, not a campaign report (give --encounter K)");
  }
  const auto* search = std::get_if<reports::FalsifyReport>(&report);
  const nlohmann::json& worst = search
                                    ? search->document.at("worst")
                                    : std::get<reports::EstimateReport>(report).document.value("worst", nlohmann::json::array());
  if (rank == 0 || rank > worst.size()) {
    throw engine::InputError(path + ": --worst " + std::to_string(rank) + ": the report keeps " + std::to_string(worst.size()) +
                             (search ? " encounter(s)" : " run(s)") + ", ranked from 1");
  }
  const std::string at = "/worst/" + std::to_string(rank - 1) + "/config";
  if (!worst[rank - 1].is_object() || !worst[rank - 1].contains("config") || !worst[rank - 1]["config"].is_object()) {
    throw engine::InputError(path + ": " + at + ": must be a scenario config (an object)");
  }
  engine::ConfigFromJson(worst[rank - 1]["config"], path + " " + at);  // it replays: checked now
  Out(nlohmann::ordered_json::parse(worst[rank - 1]["config"].dump()).dump(2) + "\n");
  return 0;
}

// Encounter k of a campaign (or of a campaign report's config) as a replayable config.
int Sample(const std::string& path, std::uint64_t k) {
  CampaignArgs sa;
  sa.config = path;
  // A campaign report holds its campaign's config: its encounters can be drawn from it.
  const nlohmann::json probe = path.empty() ? nlohmann::json() : engine::ReadJsonFile(path, engine::kReportLimits);
  const bool from_report = probe.is_object() && probe.value("schema", std::string()) == "saa.report";
  if (from_report) reports::ParseCampaignReport(probe, path);
  const sampler::CampaignConfig c =
      from_report ? sampler::CampaignFromJson(probe["config"], path + " /config") : LoadCampaign(sa);
  Out(reports::SampledEncounterJson(c, k).dump(2) + "\n");
  return 0;
}

}  // namespace

Command AddEstimate(CLI::App& app, const std::vector<std::string>& argv) {
  auto a = std::make_shared<EstimateArgs>();
  sampler::EstimateOptions& o = a->options;
  CLI::App* sub = app.add_subcommand("estimate", "Estimate an avoider's collision probability per encounter (rare events)");
  AddModelOptions(sub, a->campaign, "Seed of the noise and the estimator (default: the config's campaign seed, 1)");
  sub->add_option("--avoider", a->avoider, "Avoider (" + AvoiderNamesText() + ")")->required();
  sub->add_option("--method", a->method,
                  "mc (naive Monte Carlo, the default), ce (cross-entropy importance sampling), ams (adaptive multilevel "
                  "splitting) or mixture (importance sampling from a mixture with a component per failure mode)")
      ->check(CLI::IsMember({"mc", "ce", "ams", "mixture"}));
  sub->add_option("--relative-error", o.relative_error, "Stop at this relative error (default 0.2)")
      ->check(CLI::Range(1e-6, 10.0));
  sub->add_option("--max-runs", o.max_runs, "Stop after this many runs in all (default 100000)")
      ->check(CLI::Range(std::uint64_t{1}, sampler::kMaxEncounters));
  sub->add_option("--out", a->out, "Report file (JSON, written atomically; default saa_estimate.json)");
  sub->add_option("--journal", a->campaign.journal, "Append every scored batch here, for --resume");
  sub->add_flag("--resume", a->campaign.resume, "Continue the estimate in --journal (the same config and options)")
      ->needs("--journal");
  sub->add_flag("--allow-other-build", a->campaign.allow_other_build,
                "Resume a journal that another build of saa began (the report then names every build)")
      ->needs("--resume");
  sub->add_option("--keep", o.keep_worst, "Keep this many lowest-scoring runs (default 10)")->check(CLI::Range(0, 10000));
  sub->add_option("--ce-samples", o.ce_samples, "Runs per cross-entropy stage (default 1000)")->check(CLI::Range(10, 10000000));
  sub->add_option("--particles", o.ams_particles, "Splitting particles (default 200)")->check(CLI::Range(2, 10000000));
  sub->add_option("--kill", o.ams_kill, "Particles killed per splitting level (default 20)")->check(CLI::Range(1, 10000000));
  sub->add_option("--moves", o.ams_moves, "Metropolis-Hastings moves per clone and level (default 5)")
      ->check(CLI::Range(1, 1000));
  sub->add_option("--mixture-samples", o.mixture_samples, "Runs per mixture stage and final batch (default 400)")
      ->check(CLI::Range(10, 10000000));
  sub->add_option("--defensive", o.mixture_defensive, "The prior's share of the mixture proposal (default 0.2)")
      ->check(CLI::Range(0.01, 0.99));
  sub->add_option("--min-elites", o.mixture_min_elites, "Elite runs a failure mode needs for a component (default 5)")
      ->check(CLI::Range(1, 10000000));
  sub->add_option("--max-components", o.mixture_max_components, "Mixture components besides the prior (default 12)")
      ->check(CLI::Range(1, 1000));
  Command c{sub, [a, &argv] { return Estimate(*a, argv); }};
  c.mpi = true;
  return c;
}

Command AddFalsify(CLI::App& app) {
  auto a = std::make_shared<FalsifyArgs>();
  sampler::FalsifyOptions& o = a->search.options;
  CLI::App* sub = app.add_subcommand("falsify", "Search the encounter model for the worst encounters of an avoider");
  AddModelOptions(sub, a->campaign, "Seed of the search (default: the config's campaign seed, 1)");
  sub->add_option("--avoider", a->avoider, "Avoider whose lowest min R_d to find (" + AvoiderNamesText() + ")");
  sub->add_option("--differential", a->differential, "A,B: encounters where A collides and B passes clearest");
  sub->add_option("--method", a->method, "crs2 (the default), isres, mlsl, direct (NLopt) or random (draws from p)")
      ->check(CLI::IsMember({"crs2", "isres", "mlsl", "direct", "random"}));
  sub->add_option("--budget", o.budget, "Evaluations in all (default 2000)")
      ->check(CLI::Range(std::uint64_t{1}, sampler::kMaxEncounters));
  sub->add_option("--starts", o.starts, "Independent search instances, run in parallel (default 4)")->check(CLI::Range(1, 4096));
  sub->add_option("--out", a->out, "Report file (JSON, written atomically; default saa_falsify.json)");
  sub->add_option("--keep", o.keep, "Keep this many worst encounters (default 10)")->check(CLI::Range(0, 10000));
  sub->add_option("--min-log-density", o.min_log_density,
                  "Penalise encounters below this log p(x), to stay among plausible ones");
  sub->add_option("--density-penalty", o.density_penalty, "Metres of score per nat below it (default 0.5)")
      ->check(CLI::Range(0.0, 1e6));
  sub->add_option("--html", a->html, "Also draw the report as a page here (HTML, written atomically), as saa report does");
  sub->add_option("--replays", a->replays, "Worst encounters flown again and drawn on the page (default 2)")
      ->check(CLI::Range(0, 100))
      ->needs("--html");
  return {sub, [a] { return Falsify(*a); }};
}

Command AddSample(CLI::App& app) {
  struct Args {
    std::string path;
    std::uint64_t k = 0, worst = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub =
      app.add_subcommand("sample", "Print encounter K of a campaign, or a report's kept encounter, as a replayable config");
  sub->add_option("CONFIG", a->path,
                  "Campaign config, or a campaign report (its config), or with --worst a falsification or estimate report; "
                  "default: the built-in default campaign")
      ->check(CLI::ExistingFile);
  CLI::Option* encounter = sub->add_option("--encounter", a->k, "Encounter index");
  CLI::Option* worst = sub->add_option("--worst", a->worst, "The report's kept encounter of this rank (from 1)");
  encounter->excludes(worst);
  return {sub, [a, encounter, worst] {
            if (!encounter->count() && !worst->count())
              throw engine::InputError("saa sample: give --encounter K or --worst RANK");
            return worst->count() ? SampleKept(a->path, a->worst) : Sample(a->path, a->k);
          }};
}

}  // namespace saa::cli
