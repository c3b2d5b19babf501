// saa sweep: every point of a design flown as a campaign on the same encounters.

#include "reports/sweep.h"

#include <cstdio>

#include "cli/cli.h"
#include "reports/estimate.h"
#include "runner/output_file.h"
#include "sampler/estimate.h"

namespace saa::cli {
namespace {

struct SweepArgs {
  std::string sweep, out = "saa_sweep.json", records, journal, shard;
  bool resume = false, allow_other_build = false;
  int threads = 0;
  std::int64_t point_config = -1;  // print this point's campaign file instead of flying
  std::string estimate;            // fly each point through this estimator instead
  sampler::EstimateOptions options;
  int Threads() const {
    CampaignArgs c;
    c.threads = threads;
    return c.Threads();
  }
};

void PrintPlan(const sampler::SweepConfig& s, const reports::SweepOptions& o) {
  const sampler::CampaignConfig& c = s.points.front().campaign;
  std::string axes;
  for (const sampler::SweepAxis& a : s.axes)
    axes += Format("%s%s (%zu values)", axes.empty() ? "" : " x ", a.name.c_str(), a.values.size());
  Out(Format("sweep: %zu points (%s: %s), %llu encounters each from %llu, seed %llu, avoiders %s, %d thread(s)%s\n",
             s.points.size(), s.design == sampler::SweepDesign::kGrid ? "grid" : "latin hypercube", axes.c_str(),
             static_cast<unsigned long long>(c.encounters), static_cast<unsigned long long>(c.first),
             static_cast<unsigned long long>(c.seed), JoinCommas(c.avoiders).c_str(), o.fly.threads,
             o.fly.executor ? (" per rank, " + o.fly.executor->Describe()).c_str() : ""));
  if (!o.fly.shard.whole()) {
    Out(Format("shard %s of every point; merge the parts with saa merge\n", runner::ShardName(o.fly.shard).c_str()));
  }
}

// saa sweep --estimate: every point and avoider through the estimator. Under mpirun every rank
// runs the same estimators, each batch's runs spread over the ranks; rank 0 alone speaks.
int EstimateSweep(const SweepArgs& a, const sampler::SweepConfig& s, Ranks& ranks, int threads) {
  if (!a.journal.empty() || !a.shard.empty() || !a.records.empty()) {
    throw engine::InputError(
        "saa sweep --estimate: --journal, --shard and --records are for campaign sweeps (an estimator "
        "runs as long as its stopping rule needs, so its runs are neither blocks nor records)");
  }
  sampler::EstimateOptions o = a.options;
  o.method = sampler::EstimateMethodFromName(a.estimate);
  reports::CheckEstimateOptions(s.points.front().campaign.avoiders.back(), o);
  o.seed = s.points.front().campaign.seed;  // one seed: the model's noise and the estimator's draws
  std::unique_ptr<runner::OutputFile> report;
  if (ranks.speaks()) {
    CheckDistinctOutputs({{"--out", a.out}, {"SWEEP", a.sweep}});
    report = std::make_unique<runner::OutputFile>(a.out);  // before any work
  }
  reports::EstimateRunOptions run;
  run.threads = threads;
  run.executor = ranks.Executor(threads, nullptr);
  if (!ranks.active()) {
    run.cancel = StopFlag();
    InstallStopHandlers(Stopping::kEstimate);
  }
  if (ranks.speaks()) {
    Out(Format(
        "sweep: %zu points, each avoider's P(collision) by %s to relative error %.3g (at most %llu runs each), %d thread(s)%s\n",
        s.points.size(), a.estimate.c_str(), o.relative_error, static_cast<unsigned long long>(o.max_runs), threads,
        ranks.active() ? Format(" per rank, %d MPI rank(s)", ranks.size()).c_str() : ""));
  }
  reports::SweepEstimates r;
  try {
    r = reports::EstimateSweep(s, o, run, [&](std::size_t point, const std::string& avoider) {
      if (ranks.speaks()) std::fprintf(stderr, "sweep: point %zu of %zu, %s\n", point + 1, s.points.size(), avoider.c_str());
    });
  } catch (const reports::EstimateInterrupted&) {
    Out("sweep: stopped before it finished, so no report was written\n");
    return ExitForSignal();
  }
  if (!ranks.speaks()) return 0;
  const nlohmann::ordered_json doc = reports::SweepEstimateReportJson(s, o, r);
  Out(reports::SweepSummaryTable(doc));
  Out(Format("%llu runs in %.2f s wall\n", static_cast<unsigned long long>(doc["runs"].get<std::uint64_t>()), r.wall_time_s));
  report->Write(doc.dump(2) + "\n");
  report->Commit();
  Out(Format("report: %s\n", a.out.c_str()));
  return 0;
}

int Sweep(const SweepArgs& a, const std::vector<std::string>& argv) {
  Ranks ranks("sweep");
  const sampler::SweepConfig s = runner::LoadSweep(a.sweep);
  if (a.point_config >= 0) {
    if (static_cast<std::uint64_t>(a.point_config) >= s.points.size()) {
      throw engine::InputError("--point-config " + std::to_string(a.point_config) + ": the sweep has points 0.." +
                               std::to_string(s.points.size() - 1));
    }
    Out(sampler::PointCampaignJson(s, static_cast<std::size_t>(a.point_config)).dump(2) + "\n");
    return 0;
  }
  const int threads = a.Threads();
  if (!a.estimate.empty()) return EstimateSweep(a, s, ranks, threads);
  // Under mpirun: rank 0 flies the sweep as below; every other rank serves each point in turn.
  if (!ranks.speaks()) {
    for (const sampler::SweepPoint& p : s.points) {
      if (const int rc = ranks.Serve(p.campaign, threads); rc != 0) return rc;
    }
    return 0;
  }
  CheckDistinctOutputs({{"--out", a.out}, {"--records", a.records}, {"--journal", a.journal}, {"SWEEP", a.sweep}});
  runner::OutputFile report(a.out);  // before any work: an unwritable report fails now
  std::unique_ptr<runner::OutputFile> records;
  if (!a.records.empty()) records = std::make_unique<runner::OutputFile>(a.records);
  reports::SweepOptions o;
  if (records) {
    o.keep = [&](std::size_t point, const runner::EncounterRecord& r) {
      nlohmann::ordered_json line = {{"point", point}};
      const nlohmann::ordered_json record = runner::RecordToJson(r, s.points[point].campaign.avoiders);  // outlives the loop
      for (const auto& [key, value] : record.items()) line[key] = value;
      records->Write(line.dump() + "\n");
    };
  }
  o.fly.threads = threads;
  if (!a.shard.empty()) o.fly.shard = runner::ParseShard(a.shard);
  InstallStopHandlers(Stopping::kCampaign);
  o.fly.executor = ranks.Executor(threads, StopFlag());
  o.fly.journal = a.journal, o.fly.resume = a.resume, o.fly.allow_other_build = a.allow_other_build;
  o.fly.cancel = StopFlag();
  o.fly.warn = [](const std::string& w) { std::fprintf(stderr, "saa: warning: %s\n", w.c_str()); };
  o.fly.progress = ProgressPrinter("sweep", "point-encounters");
  std::string mpi;
  if (ranks.active()) {
    o.before_point = [&](std::size_t, const sampler::CampaignConfig& c) { ranks.Greet(c); };
    o.after_point = [&](std::size_t, const sampler::CampaignConfig&) { mpi = ranks.Finish(StopRequested()); };
  }
  PrintPlan(s, o);
  const reports::SweepResult r = reports::RunSweep(s, o);
  Out(mpi);
  const nlohmann::ordered_json doc = reports::SweepReportJson(s, r);
  Out(reports::SweepSummaryTable(doc));
  std::uint64_t runs = 0;
  double simulated = 0.0;
  for (const reports::CampaignResult& p : r.points) {
    for (const reports::AvoiderAggregate& agg : p.avoiders) runs += agg.runs, simulated += agg.simulated_s.Value();
  }
  Out(Format("%llu encounter-runs (%llu blocks from the journal) in %.2f s wall: %.0fx real time\n",
             static_cast<unsigned long long>(runs), static_cast<unsigned long long>(r.resumed_blocks), r.wall_time_s,
             simulated / std::max(r.wall_time_s, 1e-9)));
  if (records) records->Commit();
  report.Write(doc.dump(2) + "\n");
  report.Commit();
  Out(Format("report: %s%s\n", a.out.c_str(), doc["complete"].get<bool>() ? "" : " (partial)"));
  if (records) Out(Format("records: %s\n", a.records.c_str()));
  if (r.interrupted) {
    Out(a.journal.empty() ? std::string("no --journal was given, so the finished points are only in this report\n")
                          : "resume with: " + ResumeCommand(argv) + "\n");
    return ExitForSignal();
  }
  return 0;
}

}  // namespace

Command AddSweep(CLI::App& app, const std::vector<std::string>& argv) {
  auto a = std::make_shared<SweepArgs>();
  CLI::App* sub =
      app.add_subcommand("sweep", "Fly a design of configs (a grid or Latin hypercube over any keys) on the same encounters");
  sub->add_option("SWEEP", a->sweep, "Sweep file: a base campaign, avoiders and axes (docs/sweeps.md)")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--out", a->out, "Sweep report (JSON, written atomically; default saa_sweep.json)");
  sub->add_option("--records", a->records, "Per-encounter records of every point (JSON lines, each with its \"point\")");
  sub->add_option("--threads", a->threads, "Worker threads (default: all cores)")->check(CLI::Range(1, 1024));
  sub->add_option("--journal", a->journal, "Append every point's finished blocks here, for --resume");
  sub->add_flag("--resume", a->resume, "Continue the sweep in --journal")->needs("--journal");
  sub->add_flag("--allow-other-build", a->allow_other_build,
                "Resume a journal that another build of saa began (the report then names every build)")
      ->needs("--resume");
  sub->add_option("--shard", a->shard,
                  "Fly only part I of N of every point's encounters (I/N, from 0; :interleaved or :contiguous) and "
                  "write a partial report for saa merge");
  sub->add_option("--point-config", a->point_config,
                  "Print point I's campaign file (saa campaign flies it alone) instead of flying the sweep")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--estimate", a->estimate,
                  "Fly each point through saa estimate by this method (mc, ce, ams or mixture) instead of a campaign: rates "
                  "under the point's encounter model with their intervals")
      ->check(CLI::IsMember({"mc", "ce", "ams", "mixture"}));
  sub->add_option("--relative-error", a->options.relative_error, "--estimate: stop at this relative error (default 0.2)")
      ->needs("--estimate");
  sub->add_option("--max-runs", a->options.max_runs, "--estimate: at most this many runs per estimate (default 100000)")
      ->needs("--estimate");
  Command c{sub, [a, &argv] { return Sweep(*a, argv); }};
  c.mpi = true;
  return c;
}

}  // namespace saa::cli
