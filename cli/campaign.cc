// saa campaign and saa merge.

#include "reports/campaign.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>

#include "cli/cli.h"
#include "reports/merge.h"
#include "reports/sweep.h"
#include "runner/output_file.h"

namespace saa::cli {
namespace {

// What the campaign is about to fly: its size, its shard, its plugins.
void PrintPlan(const sampler::CampaignConfig& c, const reports::RunOptions& o) {
  Out(Format("campaign: %llu encounters from %llu, seed %llu, avoiders %s, %s perception, %d thread(s)%s\n",
             static_cast<unsigned long long>(c.encounters), static_cast<unsigned long long>(c.first),
             static_cast<unsigned long long>(c.seed), JoinCommas(c.avoiders).c_str(),
             std::string(engine::ToString(c.base.perception.mode)).c_str(), o.threads,
             o.executor ? (" per rank, " + o.executor->Describe()).c_str() : ""));
  if (!o.shard.whole()) {
    const std::uint64_t n_blocks = runner::CampaignBlocks(c);
    Out(Format("shard %s: %zu of %llu blocks of %d encounters; merge the parts with saa merge\n",
               runner::ShardName(o.shard).c_str(), runner::ShardBlocks(o.shard, n_blocks).size(),
               static_cast<unsigned long long>(n_blocks), c.block_size));
  }
  for (const auto& p : runner::PluginsJson(c.avoiders)) {
    Out(Format("plugin: %s from %s, sha256 %s\n", p["name"].get<std::string>().c_str(), p["path"].get<std::string>().c_str(),
               p["sha256"].get<std::string>().c_str()));
  }
}

// The table and the throughput.
void PrintSummary(const sampler::CampaignConfig& c, const reports::CampaignResult& r) {
  Out(reports::CampaignSummaryTable(c, r));
  double simulated = 0.0;
  for (const auto& agg : r.avoiders) simulated += agg.simulated_s.Value();
  Out(Format("%llu encounters (%llu from the journal) in %.2f s wall: %.1f encounter-runs/s, %.0fx real time\n",
             static_cast<unsigned long long>(r.encounters_done), static_cast<unsigned long long>(r.resumed_encounters),
             r.wall_time_s, static_cast<double>((r.encounters_done - r.resumed_encounters) * c.avoiders.size()) / r.wall_time_s,
             simulated / r.wall_time_s));
}

// Where the report went, and how to resume a partial run.
void PrintWhere(const sampler::CampaignConfig& c, const CampaignArgs& a, const reports::RunOptions& o,
                const reports::CampaignResult& r, const std::vector<std::string>& argv) {
  const bool shard_done = !o.shard.whole() && r.encounters_done == runner::ShardEncounters(c, o.shard);
  const bool partial = r.encounters_done < c.encounters && !shard_done;
  std::string note;
  if (shard_done) {
    note = Format(" (shard %s: encounters %s)", runner::ShardName(o.shard).c_str(), runner::DescribeRanges(r.covered, 4).c_str());
  } else if (partial) {
    note = Format(" (partial: encounters %s of [%llu, %llu))", runner::DescribeRanges(r.covered, 4).c_str(),
                  static_cast<unsigned long long>(c.first), static_cast<unsigned long long>(c.first + c.encounters));
  }
  Out(Format("report: %s%s\n", a.out.c_str(), note.c_str()));
  if (!a.records.empty()) Out(Format("records: %s\n", a.records.c_str()));
  if (!partial) return;
  if (a.journal.empty()) {
    Out("no --journal was given, so the finished encounters are only in this report; add --journal FILE to make a "
        "campaign resumable\n");
  } else {
    Out("resume with: " + ResumeCommand(argv) + "\n");
  }
}

int Campaign(const CampaignArgs& a, const std::vector<std::string>& argv) {
  // Under mpirun: rank 0 runs the campaign as below, with the other ranks flying blocks for it.
  Ranks ranks("campaign");
  if (!ranks.speaks()) return ranks.Serve(LoadCampaign(a), a.Threads());
  CheckDistinctOutputs({{"--out", a.out}, {"--records", a.records}, {"--journal", a.journal}});
  const sampler::CampaignConfig c = LoadCampaign(a);
  runner::OutputFile report(a.out);  // before any work: an unwritable report fails now
  reports::RunOptions options;
  options.threads = a.Threads();
  if (!a.shard.empty()) options.shard = runner::ParseShard(a.shard);
  InstallStopHandlers(Stopping::kCampaign);
  options.executor = ranks.Executor(options.threads, StopFlag());
  ranks.Greet(c);  // every rank says hello
  options.journal = a.journal, options.resume = a.resume, options.records = a.records, options.stop_after = a.stop_after;
  options.allow_other_build = a.allow_other_build;
  options.cancel = StopFlag();
  options.warn = [](const std::string& w) { std::fprintf(stderr, "saa: warning: %s\n", w.c_str()); };
  options.progress = ProgressPrinter("campaign", "encounters");
  PrintPlan(c, options);
  const reports::CampaignResult r = reports::RunCampaign(c, options);
  Out(ranks.Finish(StopRequested()));
  PrintSummary(c, r);
  report.Write(reports::CampaignReportJson(c, r).dump(2) + "\n");
  report.Commit();
  PrintWhere(c, a, options, r, argv);
  return r.interrupted ? ExitForSignal() : 0;
}

struct MergeArgs {
  std::vector<std::string> parts;
  std::string out = "saa_report.json";
  std::string records;                    // the merged records file; none when empty
  std::vector<std::string> part_records;  // one per part; default: beside each part
  bool allow_partial = false;
};

int Merge(const MergeArgs& a) {
  const std::vector<std::string>& parts = a.parts;
  const std::string& out = a.out;
  std::vector<std::string> part_records = a.part_records;
  if (!a.records.empty() && part_records.empty()) {
    for (const std::string& p : parts) part_records.push_back(reports::RecordsBeside(p));
  }
  if (part_records.size() != (a.records.empty() ? 0 : parts.size())) {
    throw engine::InputError("merge: --part-records names " + std::to_string(part_records.size()) + " files for " +
                             std::to_string(parts.size()) + " parts: give one per part, in the parts' order");
  }
  std::vector<std::pair<std::string, std::string>> files{{"--out", out}};
  if (!a.records.empty()) files.emplace_back("--records", a.records);
  for (const std::string& p : parts) files.emplace_back("PART", p);
  for (const std::string& p : part_records) files.emplace_back("part records", p);
  CheckDistinctOutputs(files);     // a part named twice, or an output over an input, is refused
  runner::OutputFile report(out);  // before any work: an unwritable report fails now
  if (reports::IsSweepDocument(nlohmann::json(reports::ReadReportPart(parts.front()).report))) {
    if (!a.records.empty()) throw engine::InputError("merge: --records: a sweep's parts have no records files");
    const nlohmann::ordered_json doc = reports::MergeSweeps(parts, a.allow_partial);
    Out(Format("merge: %zu part(s) of sweep %s: %llu points\n", parts.size(), doc["sweep_hash"].get<std::string>().c_str(),
               static_cast<unsigned long long>(doc["points_count"].get<std::uint64_t>())));
    Out(reports::SweepSummaryTable(doc));
    report.Write(doc.dump(2) + "\n");
    report.Commit();
    Out(Format("report: %s%s\n", out.c_str(), doc["complete"].get<bool>() ? "" : " (incomplete)"));
    return 0;
  }
  std::unique_ptr<runner::OutputFile> records;
  if (!a.records.empty()) records = std::make_unique<runner::OutputFile>(a.records);
  const reports::MergeResult m = reports::MergeReports(parts, a.allow_partial);
  if (records) reports::MergeRecords(m, parts, part_records, *records);
  const std::uint64_t requested = m.report["encounters_requested"].get<std::uint64_t>();
  const std::uint64_t first = m.report["first_encounter"].get<std::uint64_t>();
  Out(Format("merge: %zu part(s) of campaign %s (seed %llu): encounters %s of [%llu, %llu)\n", parts.size(),
             m.report["campaign_hash"].get<std::string>().c_str(),
             static_cast<unsigned long long>(m.report["seed"].get<std::uint64_t>()), runner::DescribeRanges(m.covered, 4).c_str(),
             static_cast<unsigned long long>(first), static_cast<unsigned long long>(first + requested)));
  Out(reports::CampaignSummaryTable(m.report));
  report.Write(m.report.dump(2) + "\n");
  if (records) records->Commit();
  report.Commit();
  if (records) Out(Format("records: %s\n", a.records.c_str()));
  Out(Format("report: %s%s\n", out.c_str(),
             m.missing.empty() ? ""
                               : Format(" (incomplete: %llu encounters missing: %s)",
                                        static_cast<unsigned long long>(runner::RangesCount(m.missing)),
                                        runner::DescribeRanges(m.missing, 4).c_str())
                                     .c_str()));
  return 0;
}

}  // namespace

Command AddCampaign(CLI::App& app, const std::vector<std::string>& argv) {
  auto a = std::make_shared<CampaignArgs>();
  CLI::App* sub = app.add_subcommand("campaign", "Fly every avoider through many sampled encounters; report");
  sub->add_option("CONFIG", a->config, "Campaign config; default: the built-in default campaign")->check(CLI::ExistingFile);
  sub->add_option("--encounters", a->encounters, "Number of encounters (default: the config's; 1000 in the built-in campaign)")
      ->check(CLI::PositiveNumber);
  sub->add_option_function<std::uint64_t>(
      "--first", [a](std::uint64_t v) { a->first = v, a->has_first = true; },
      "First encounter index, to run any range alone (default: the config's, 0)");
  sub->add_option_function<std::uint64_t>(
      "--seed", [a](std::uint64_t v) { a->seed = v, a->has_seed = true; }, "Campaign seed (default: the config's, 1)");
  sub->add_option("--avoiders", a->avoiders, "Comma-separated avoiders (" + AvoiderNamesText() + "; default: the config's)");
  sub->add_option("--perception", a->perception, "lidar or ground_truth (default: the config's; lidar in the built-in ones)")
      ->check(CLI::IsMember({"lidar", "ground_truth"}));
  sub->add_option("--threads", a->threads, "Worker threads (default: all cores)")->check(CLI::Range(1, 1024));
  sub->add_option("--out", a->out, "Report file (JSON, written atomically; default saa_report.json)");
  sub->add_option("--records", a->records, "Per-encounter records (JSON lines)");
  sub->add_option("--journal", a->journal, "Append finished blocks here, for --resume");
  sub->add_flag("--resume", a->resume, "Continue the campaign in --journal")->needs("--journal");
  sub->add_flag("--allow-other-build", a->allow_other_build,
                "Resume a journal that another build of saa began (the report then names every build)")
      ->needs("--resume");
  sub->add_option("--stop-after", a->stop_after, "Run at most this many new encounters now (resume later)");
  sub->add_option("--shard", a->shard,
                  "Run only part I of N (I/N, from 0; :interleaved blocks, the default, or :contiguous) and write a "
                  "partial report for saa merge");
  Command c{sub, [a, &argv] { return Campaign(*a, argv); }};
  c.mpi = true;
  return c;
}

Command AddMerge(CLI::App& app) {
  auto a = std::make_shared<MergeArgs>();
  CLI::App* sub = app.add_subcommand("merge", "Combine the reports of disjoint parts of one campaign (or sweep) into its report");
  sub->add_option("PART", a->parts, "Reports of shards or encounter ranges of one campaign, or of shards of one sweep")
      ->required()
      ->check(CLI::ExistingFile);
  sub->add_option("--out", a->out, "Merged report (JSON, written atomically; default saa_report.json)");
  sub->add_option("--records", a->records,
                  "Also merge the parts' records into this file (JSON lines, in encounter order); each part's are "
                  "beside it (part-3.json: part-3.jsonl) unless --part-records names them");
  sub->add_option("--part-records", a->part_records, "The parts' records files, one per PART, in the same order")
      ->needs("--records")
      ->check(CLI::ExistingFile);
  sub->add_flag("--allow-partial", a->allow_partial, "Merge even when encounters are missing; the report is marked incomplete");
  Command c{sub, [a] { return Merge(*a); }};
  c.plugins = false;
  return c;
}

}  // namespace saa::cli
