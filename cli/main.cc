// saa: the command-line front end. Parses arguments, loads configs, calls the library.
// Exit codes: 0 success, 1 a run-time failure (e.g. a file that cannot be written),
// 2 bad input (usage, config, report or journal) detected before any work, 128 + N for a
// campaign stopped by signal N (130 for SIGINT, 143 for SIGTERM).

#include <omp.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "avoiders/avoider.h"
#include "avoiders/conformance.h"
#include "avoiders/plugins.h"
#include "engine/config.h"
#include "pages/export.h"
#include "pages/flight.h"
#include "pages/report_page.h"
#include "reports/campaign.h"
#include "reports/config_doc.h"
#include "reports/estimate.h"
#include "reports/falsify.h"
#include "reports/journal.h"
#include "reports/merge.h"
#include "reports/output_file.h"
#include "reports/replay.h"
#include "reports/report_reader.h"
#include "reports/statistics.h"
#include "reports/versions.h"
#include "sampler/sampler.h"
#ifdef SAA_WITH_MPI
#include "cluster/mpi.h"
#endif

namespace {

constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

#if defined(SAA_SIMD_AVX2)
// A build for AVX2 (SAA_SIMD) on a processor without it would die of SIGILL at its first AVX
// instruction, which may come in any static constructor. This one runs before them (priority
// 101, before the default) and is itself compiled for the baseline, so it can say why instead.
[[gnu::target("no-avx,no-avx2"), gnu::constructor(101)]] void RefuseAProcessorWithoutAvx2() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx2")) return;
  static const char kMessage[] =
      "saa: this build of saa uses AVX2 instructions, which this processor does not have; build it on this "
      "machine (cmake -DSAA_SIMD=auto, the default) or for any x86-64 processor (cmake -DSAA_SIMD=sse2)\n";
  [[maybe_unused]] const ssize_t n = write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
  _exit(kExitFailure);
}
#endif

// stdout, every write checked: a full disk or a closed pipe is an error, never exit 0.
void Out(std::string_view s) { saa::reports::WriteAll(STDOUT_FILENO, s, "stdout"); }

[[gnu::format(printf, 1, 2)]] std::string Format(const char* fmt, ...) {
  va_list args;
  va_start(args, fmt);
  va_list again;
  va_copy(again, args);
  const int n = std::vsnprintf(nullptr, 0, fmt, args);
  va_end(args);
  std::string out(static_cast<std::size_t>(std::max(n, 0)), '\0');
  std::vsnprintf(out.data(), out.size() + 1, fmt, again);
  va_end(again);
  return out;
}

// SIGINT and SIGTERM during a campaign or a one-process estimate: the first asks the runner to
// stop after dropping the block (or batch) in flight; a second exits at once (the journal is
// valid: each block or batch is one write).
std::atomic<bool> g_stop{false};
volatile std::sig_atomic_t g_signal = 0;
// What the first signal says: a campaign writes a partial report, an estimate only its journal.
constexpr char kCampaignStopping[] =
    "\nsaa: stopping: finishing the journal and the partial report (signal again to quit at once)\n";
constexpr char kEstimateStopping[] = "\nsaa: stopping: finishing the journal (signal again to quit at once)\n";
const char* g_stopping = kCampaignStopping;
std::size_t g_stopping_size = sizeof kCampaignStopping - 1;

extern "C" void OnStopSignal(int sig) {
  if (g_signal != 0) {
    saa::reports::RemoveTemporaryFilesFromSignalHandler();
    _exit(128 + sig);
  }
  g_signal = sig;
  g_stop.store(true);
  [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, g_stopping, g_stopping_size);
}

// An MPI worker rank stops flying on SIGINT or SIGTERM (mpirun forwards them), quietly: rank 0
// speaks for the job.
extern "C" void OnWorkerSignal(int sig) {
  g_signal = sig;
  g_stop.store(true);
}

// Every other command quits at once on SIGINT or SIGTERM, leaving no temporary file behind.
extern "C" void OnQuitSignal(int sig) {
  saa::reports::RemoveTemporaryFilesFromSignalHandler();
  _exit(128 + sig);
}

void InstallHandlers(void (*handler)(int)) {
  struct sigaction sa {};
  sa.sa_handler = handler;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

// The command line, quoted for a POSIX shell, to print the exact command that resumes.
std::string ShellQuote(const std::string& arg) {
  if (!arg.empty() &&
      arg.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-./=:,+@%") == std::string::npos) {
    return arg;
  }
  std::string out = "'";
  for (char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// The exact command line that resumes this run from its journal, for the user to copy.
std::string ResumeCommand(const std::vector<std::string>& argv) {
  std::string resume;
  for (const std::string& arg : argv) resume += (resume.empty() ? "" : " ") + ShellQuote(arg);
  if (std::find(argv.begin(), argv.end(), "--resume") == argv.end()) resume += " --resume";
  return resume;
}

// One rough line on what a config will cost, for saa validate: the quantities that drive it
// and a time from the throughput measured on the reference machine (2-core VM, 2026-12-15):
// about 3 500x real time per core at dt = 1 ms for the cheap avoiders with LIDAR, both threads
// busy (the default campaign's 150 000 simulated seconds in 22.5 s on 2 threads), and about 1.2 s
// of Ipopt per 30 s encounter for mpc (1.0-1.5 s).
std::string CostLine(const saa::engine::Config& c, const std::vector<std::string>& avoiders, std::uint64_t encounters) {
  const double steps = c.scenario.duration_s / c.sim.dt_s;
  const saa::engine::LidarConfig& l = c.perception.lidar;
  const double beams = std::floor(l.fov_deg / l.resolution_deg) + 1, scans = c.scenario.duration_s * l.rate_hz;
  const double slowdown = 1e-3 / c.sim.dt_s;  // the work per simulated second grows with 1/dt
  double core_s = 0.0;
  for (const std::string& a : avoiders) {
    const double real_time_factor = a == "mpc" ? 25.0 : 3500.0;
    core_s += static_cast<double>(encounters) * c.scenario.duration_s * slowdown / real_time_factor;
  }
  const bool lidar = c.perception.mode == saa::engine::PerceptionMode::kLidar;
  return Format(
      "cost: %llu encounter(s) x %zu avoider(s) x %.0f steps of %g ms%s; roughly %.3g core-s (%.3g s on %d thread(s))\n",
      static_cast<unsigned long long>(encounters), avoiders.size(), steps, c.sim.dt_s * 1e3,
      lidar ? Format(", %.0f LIDAR scans of %.0f beams each", scans, beams).c_str() : ", ground-truth perception", core_s,
      core_s / std::max(1, omp_get_max_threads()), std::max(1, omp_get_max_threads()));
}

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

// Two outputs naming one file would overwrite each other (a report renamed over its journal
// loses the journal): refused before any work.
void CheckDistinctOutputs(const std::vector<std::pair<std::string, std::string>>& outputs) {
  namespace fs = std::filesystem;
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    for (std::size_t j = i + 1; j < outputs.size(); ++j) {
      if (outputs[i].second.empty() || outputs[j].second.empty()) continue;
      std::error_code e1, e2;
      // A device or FIFO may take several outputs (e.g. /dev/null): nothing is renamed over it.
      const fs::file_status st = fs::status(outputs[i].second, e1);
      if (!e1 && fs::exists(st) && !fs::is_regular_file(st)) continue;
      const fs::path p1 = fs::weakly_canonical(outputs[i].second, e1), p2 = fs::weakly_canonical(outputs[j].second, e2);
      if (!e1 && !e2 && p1 == p2) {
        throw saa::engine::InputError(outputs[i].first + " and " + outputs[j].first + " name the same file, " +
                                      outputs[i].second + ": give each its own");
      }
    }
  }
}

std::vector<std::string> SplitCommas(const std::string& s);

// What a page command draws besides its HTML: static figures in a directory.
struct FigureArgs {
  std::string html, dir, formats = "png,svg";
  double scale = 2.0;
};

// Checks the figure options before any work: the directory, the formats, the browser.
saa::pages::ExportOptions CheckFigureArgs(const FigureArgs& f) {
  saa::pages::ExportOptions o;
  o.png_scale = f.scale;
  o.formats = SplitCommas(f.formats);
  for (const std::string& format : o.formats) {
    if (format != "png" && format != "svg") throw saa::engine::InputError("--format " + f.formats + ": png, svg or png,svg");
  }
  if (f.dir.empty()) return o;
  if (!std::filesystem::is_directory(f.dir)) throw saa::engine::InputError("--figures " + f.dir + ": not a directory");
  saa::pages::FindChromium();  // throws, saying how to install it
  return o;
}

void WriteFigures(const saa::pages::Page& page, const FigureArgs& f, const saa::pages::ExportOptions& o) {
  if (f.dir.empty()) return;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<std::string> written = saa::pages::ExportFigures(page, f.dir, o);
  std::string list;
  for (const std::string& w : written) list += "  " + w + "\n";
  Out(Format("figures: %zu files in %.1f s\n", written.size(),
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()) + list);
}

int Replay(const std::string& config_path, const Overrides& overrides, const std::string& trace_path,
           const std::string& json_path, const FigureArgs& figures) {
  CheckDistinctOutputs({{"--trace", trace_path}, {"--json", json_path}, {"--html", figures.html}});
  const saa::engine::Config config = Load(config_path, overrides);
  const saa::pages::ExportOptions export_options = CheckFigureArgs(figures);
  // Outputs are opened before the flight: an unwritable destination fails first.
  std::unique_ptr<saa::reports::OutputFile> trace_file, json_file, html_file;
  if (!trace_path.empty()) trace_file = std::make_unique<saa::reports::OutputFile>(trace_path);
  if (!json_path.empty()) json_file = std::make_unique<saa::reports::OutputFile>(json_path);
  if (!figures.html.empty()) html_file = std::make_unique<saa::reports::OutputFile>(figures.html);
  Out(Format("config: %s\n", config_path.empty() ? "built-in default (the paper's Section VI scenario)" : config_path.c_str()));
  saa::reports::TraceRecorder trace(config);
  const bool drawn = html_file || !figures.dir.empty();
  const auto t0 = std::chrono::steady_clock::now();
  // One flight: the page's recorder (when drawn) and the trace observe the same steps.
  saa::pages::Flight flight;
  if (drawn) {
    flight = saa::pages::FlyAndRecord(config, config.sim.trace_rate_hz, [&](const saa::engine::Simulation& sim) {
      if (trace_file) trace.Observe(sim);
    });
  } else {
    flight.metrics = saa::reports::RunReplay(config, trace_path.empty() ? nullptr : &trace);
  }
  const saa::engine::RunMetrics& m = flight.metrics;
  Out(saa::reports::ReplaySummaryText(config, m));
  if (drawn) {
    saa::pages::Page page("saa replay: " + (config_path.empty() ? std::string("the paper's Section VI scenario") : config_path),
                          "avoider " + saa::pages::Escape(config.avoider.name) + ", " +
                              saa::pages::Escape(std::string(saa::engine::ToString(config.perception.mode))) + " perception, " +
                              std::to_string(config.scenario.objects.size()) + " object(s), " +
                              saa::pages::Num(config.scenario.duration_s) + " s");
    page.AddData(saa::pages::FlightDatasets(flight, "replay"));
    page.Add(saa::pages::FlightSection(flight, "replay", "The encounter", ""));
    if (html_file) {
      const std::string html = page.Html();
      html_file->Write(html);
      html_file->Commit();
      Out(Format("page: %s (%.0f KB, %zu samples, %.2f s)\n", figures.html.c_str(), static_cast<double>(html.size()) / 1e3,
                 flight.samples.size(), std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
    }
    WriteFigures(page, figures, export_options);
  }
  if (trace_file) {
    trace_file->Write(trace.csv());
    trace_file->Commit();
    Out(Format("trace: %s (%zu rows)\n", trace_path.c_str(), trace.rows()));
  }
  if (json_file) {
    json_file->Write(saa::reports::ReplaySummaryJson(config, m).dump(2) + "\n");
    json_file->Commit();
    Out(Format("summary: %s\n", json_path.c_str()));
  }
  return 0;
}

int Report(const std::string& path, const FigureArgs& figures, saa::pages::ReportPageOptions options) {
  if (figures.html.empty() && figures.dir.empty()) throw saa::engine::InputError("saa report: give --html FILE, --figures DIR or both");
  const saa::pages::ExportOptions export_options = CheckFigureArgs(figures);
  options.source = path;
  const nlohmann::json report = saa::pages::ReadPageInput(path);
  if (!figures.html.empty() && std::filesystem::exists(figures.html) && std::filesystem::equivalent(figures.html, path)) {
    throw saa::engine::InputError("--html " + figures.html + ": is the report itself");
  }
  std::unique_ptr<saa::reports::OutputFile> html_file;
  if (!figures.html.empty()) html_file = std::make_unique<saa::reports::OutputFile>(figures.html);
  const auto t0 = std::chrono::steady_clock::now();
  const saa::pages::Page page = saa::pages::ReportPage(report, options);
  if (html_file) {
    const std::string html = page.Html();
    html_file->Write(html);
    html_file->Commit();
    Out(Format("page: %s (%.0f KB, %.2f s)\n", figures.html.c_str(), static_cast<double>(html.size()) / 1e3,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()));
  }
  WriteFigures(page, figures, export_options);
  return 0;
}

struct CampaignArgs {
  std::string config, out = "saa_report.json", records, journal, avoiders, perception, shard;
  std::uint64_t encounters = 0, first = 0, seed = 0, stop_after = 0;
  bool has_first = false, has_seed = false, resume = false;
  int threads = 0;
};

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

// The campaign as it will run: file (or built-in default), overrides, every avoider validated.
saa::sampler::CampaignConfig LoadCampaign(const CampaignArgs& a) {
  saa::sampler::CampaignConfig c = a.config.empty() ? saa::sampler::DefaultCampaign() : saa::sampler::LoadCampaign(a.config);
  const std::string source = a.config.empty() ? "built-in default campaign" : a.config;
  if (a.encounters > saa::sampler::kMaxEncounters) {
    throw saa::engine::ConfigError("--encounters " + std::to_string(a.encounters) + ": must be <= " +
                                   std::to_string(saa::sampler::kMaxEncounters) + " (split larger campaigns with --first)");
  }
  if (a.encounters > 0) c.encounters = a.encounters;
  if (a.has_first) c.first = a.first;
  if (a.has_seed) c.seed = a.seed;
  if (c.first > std::numeric_limits<std::uint64_t>::max() - c.encounters) {
    throw saa::engine::ConfigError("--first " + std::to_string(c.first) + ": first + encounters must not pass 2^64 - 1");
  }
  if (!a.avoiders.empty()) c.avoiders = SplitCommas(a.avoiders);
  if (a.perception == "lidar") c.base.perception.mode = saa::engine::PerceptionMode::kLidar;
  if (a.perception == "ground_truth") c.base.perception.mode = saa::engine::PerceptionMode::kGroundTruth;
  const std::vector<std::string> known = saa::avoiders::AvoiderNames();
  for (const std::string& name : c.avoiders) {
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      std::string valid;
      for (const std::string& k : known) valid += (valid.empty() ? "" : ", ") + k;
      throw saa::engine::ConfigError(source + ": /campaign/avoiders: \"" + name + "\" is not an avoider; valid: " + valid +
                                     " (a plugin's avoiders need --plugin LIB.so)");
    }
    saa::engine::Config probe = c.base;
    probe.avoider.name = name;
    saa::avoiders::ValidateAvoiderConfig(probe, source);
  }
  return c;
}

#ifdef SAA_WITH_MPI
// An error on one rank (bad input, an unwritable file) must not wait in MPI_Finalize for ranks
// that will never get there: the session is abandoned, the rank exits non-zero, and mpirun ends
// the job.
struct AbandonOnError {
  saa::cluster::Session* session;
  ~AbandonOnError() {
    if (session && std::uncaught_exceptions() > 0) session->Abandon();
  }
};
#endif

// True when mpirun, mpiexec or srun started this process as an MPI rank.
bool LaunchedByMpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "MPI_LOCALNRANKS"}) {
    if (std::getenv(v) != nullptr) return true;
  }
  return false;
}

int Campaign(const CampaignArgs& a, const std::vector<std::string>& argv) {
#ifdef SAA_WITH_MPI
  // Under mpirun: rank 0 runs the campaign as below, with the other ranks flying blocks for it.
  std::unique_ptr<saa::cluster::Session> mpi;
  if (LaunchedByMpi()) mpi = std::make_unique<saa::cluster::Session>();
  const AbandonOnError guard{mpi.get()};
  if (mpi && mpi->rank() > 0) {
    const saa::sampler::CampaignConfig c = LoadCampaign(a);
    InstallHandlers(OnWorkerSignal);
    const int rc = saa::cluster::RunWorker(*mpi, c, a.threads > 0 ? a.threads : omp_get_max_threads(), &g_stop);
    return rc < 0 ? 128 + static_cast<int>(g_signal) : rc;
  }
#else
  if (LaunchedByMpi()) {
    throw saa::engine::InputError(
        "this saa was built without MPI, so under mpirun every rank would fly the whole campaign: rebuild with "
        "libopenmpi-dev installed, or split the campaign with --shard I/N and saa merge");
  }
#endif
  CheckDistinctOutputs({{"--out", a.out}, {"--records", a.records}, {"--journal", a.journal}});
  const saa::sampler::CampaignConfig c = LoadCampaign(a);
  saa::reports::OutputFile report(a.out);  // before any work: an unwritable report fails now
  saa::reports::RunOptions options;
  options.threads = a.threads > 0 ? a.threads : omp_get_max_threads();
  if (!a.shard.empty()) options.shard = saa::reports::ParseShard(a.shard);
#ifdef SAA_WITH_MPI
  std::unique_ptr<saa::cluster::Coordinator> coordinator;
  if (mpi) {
    InstallHandlers(OnStopSignal);
    coordinator = std::make_unique<saa::cluster::Coordinator>(*mpi, c, options.threads, &g_stop);  // every rank says hello
    options.executor = coordinator.get();
  }
#endif
  options.journal = a.journal;
  options.resume = a.resume;
  options.records = a.records;
  options.stop_after = a.stop_after;
  options.cancel = &g_stop;
  options.warn = [](const std::string& w) { std::fprintf(stderr, "saa: warning: %s\n", w.c_str()); };
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  std::uint64_t last_decile = 0;
  options.progress = [&](std::uint64_t done, std::uint64_t total) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double rate = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
    const double eta = rate > 0 ? static_cast<double>(total - done) / rate : 0.0;
    if (tty) {
      const int width = 30, filled = static_cast<int>(width * done / std::max<std::uint64_t>(total, 1));
      std::fprintf(stderr, "\r[%s%s] %llu/%llu  %.1f enc/s  ETA %.0f s ", std::string(filled, '#').c_str(),
                   std::string(width - filled, ' ').c_str(), static_cast<unsigned long long>(done),
                   static_cast<unsigned long long>(total), rate, eta);
      if (done == total) std::fputc('\n', stderr);
    } else if (const std::uint64_t decile = 10 * done / std::max<std::uint64_t>(total, 1);
               decile > last_decile || done == total) {
      last_decile = decile;
      std::fprintf(stderr, "campaign: %llu/%llu encounters, %.1f enc/s, ETA %.0f s\n", static_cast<unsigned long long>(done),
                   static_cast<unsigned long long>(total), rate, eta);
    }
  };
  Out(Format("campaign: %llu encounters from %llu, seed %llu, avoiders %s, %s perception, %d thread(s)%s\n",
              static_cast<unsigned long long>(c.encounters), static_cast<unsigned long long>(c.first),
              static_cast<unsigned long long>(c.seed), a.avoiders.empty() ? [&] {
                std::string n;
                for (const std::string& x : c.avoiders) n += (n.empty() ? "" : ",") + x;
                return n;
              }().c_str() : a.avoiders.c_str(),
              std::string(saa::engine::ToString(c.base.perception.mode)).c_str(), options.threads,
              options.executor ? (" per rank, " + options.executor->Describe()).c_str() : ""));
  if (!options.shard.whole()) {
    const std::uint64_t n_blocks = saa::reports::CampaignBlocks(c);
    Out(Format("shard %s: %zu of %llu blocks of %d encounters; merge the parts with saa merge\n",
               saa::reports::ShardName(options.shard).c_str(), saa::reports::ShardBlocks(options.shard, n_blocks).size(),
               static_cast<unsigned long long>(n_blocks), c.block_size));
  }
  for (const auto& p : saa::reports::PluginsJson(c.avoiders)) {
    Out(Format("plugin: %s from %s, sha256 %s\n", p["name"].get<std::string>().c_str(), p["path"].get<std::string>().c_str(),
               p["sha256"].get<std::string>().c_str()));
  }
  InstallHandlers(OnStopSignal);
  const saa::reports::CampaignResult r = saa::reports::RunCampaign(c, options);
#ifdef SAA_WITH_MPI
  if (coordinator) {
    const std::vector<std::uint64_t> flown = coordinator->Finish(g_stop.load());
    std::string per_rank;
    for (std::size_t i = 0; i < flown.size(); ++i) per_rank += Format("%s%llu", i ? ", " : "", static_cast<unsigned long long>(flown[i]));
    Out(Format("mpi: blocks flown by rank 0..%zu: %s; rank 0 spent %.0f us per worker block\n", flown.size() - 1, per_rank.c_str(),
               coordinator->overhead_per_block_us()));
  }
#endif
  Out(saa::reports::CampaignSummaryTable(c, r));
  double simulated = 0.0;
  for (const auto& agg : r.avoiders) simulated += agg.simulated_s.Value();
  Out(Format("%llu encounters (%llu from the journal) in %.2f s wall: %.1f encounter-runs/s, %.0fx real time\n",
             static_cast<unsigned long long>(r.encounters_done), static_cast<unsigned long long>(r.resumed_encounters),
             r.wall_time_s, static_cast<double>((r.encounters_done - r.resumed_encounters) * c.avoiders.size()) / r.wall_time_s,
             simulated / r.wall_time_s));
  report.Write(saa::reports::CampaignReportJson(c, r).dump(2) + "\n");
  report.Commit();
  const bool shard_done = !options.shard.whole() && r.encounters_done == saa::reports::ShardEncounters(c, options.shard);
  const bool partial = r.encounters_done < c.encounters && !shard_done;
  Out(Format("report: %s%s\n", a.out.c_str(),
             shard_done ? Format(" (shard %s: encounters %s)", saa::reports::ShardName(options.shard).c_str(),
                                 saa::reports::DescribeRanges(r.covered, 4).c_str())
                              .c_str()
             : partial ? Format(" (partial: encounters %s of [%llu, %llu))", saa::reports::DescribeRanges(r.covered, 4).c_str(),
                                static_cast<unsigned long long>(c.first), static_cast<unsigned long long>(c.first + c.encounters))
                             .c_str()
                       : ""));
  if (!a.records.empty()) Out(Format("records: %s\n", a.records.c_str()));
  if (partial) {
    if (a.journal.empty()) {
      Out("no --journal was given, so the finished encounters are only in this report; add --journal FILE to make a "
          "campaign resumable\n");
    } else {
      Out("resume with: " + ResumeCommand(argv) + "\n");
    }
  }
  if (r.interrupted) {
    std::fprintf(stderr, "saa: interrupted by %s\n", g_signal == SIGTERM ? "SIGTERM" : "SIGINT");
    return 128 + static_cast<int>(g_signal);
  }
  return 0;
}

int Merge(const std::vector<std::string>& parts, const std::string& out, bool allow_partial) {
  std::vector<std::pair<std::string, std::string>> files{{"--out", out}};
  for (const std::string& p : parts) files.emplace_back("PART", p);
  CheckDistinctOutputs(files);  // a part named twice, or the report over a part, is refused
  saa::reports::OutputFile report(out);  // before any work: an unwritable report fails now
  const saa::reports::MergeResult m = saa::reports::MergeReports(parts, allow_partial);
  const std::uint64_t requested = m.report["encounters_requested"].get<std::uint64_t>();
  const std::uint64_t first = m.report["first_encounter"].get<std::uint64_t>();
  Out(Format("merge: %zu part(s) of campaign %s (seed %llu): encounters %s of [%llu, %llu)\n", parts.size(),
             m.report["campaign_hash"].get<std::string>().c_str(), static_cast<unsigned long long>(m.report["seed"].get<std::uint64_t>()),
             saa::reports::DescribeRanges(m.covered, 4).c_str(), static_cast<unsigned long long>(first),
             static_cast<unsigned long long>(first + requested)));
  Out(saa::reports::CampaignSummaryTable(m.report));
  report.Write(m.report.dump(2) + "\n");
  report.Commit();
  Out(Format("report: %s%s\n", out.c_str(),
             m.missing.empty() ? ""
                               : Format(" (incomplete: %llu encounters missing: %s)",
                                        static_cast<unsigned long long>(saa::reports::RangesCount(m.missing)),
                                        saa::reports::DescribeRanges(m.missing, 4).c_str())
                                     .c_str()));
  return 0;
}

const nlohmann::json& AvoiderOf(const nlohmann::json& report, const std::string& name, const std::string& path) {
  if (!report["avoiders"].contains(name)) throw saa::engine::InputError(path + ": no avoider \"" + name + "\" in the report");
  return report["avoiders"][name];
}

struct EstimateArgs {
  CampaignArgs campaign;
  std::string avoider, out = "saa_estimate.json";
  saa::sampler::EstimateOptions options;
};

int Estimate(EstimateArgs a, const std::vector<std::string>& argv) {
  if (a.avoider.find(',') != std::string::npos) throw saa::engine::ConfigError("--avoider " + a.avoider + ": one avoider per estimate");
  a.campaign.avoiders = a.avoider;
  saa::reports::BatchRunner runner;
  bool speaks = true;  // rank 0 alone prints and writes
#ifdef SAA_WITH_MPI
  // Under mpirun every rank runs the same estimator; each batch's runs are spread over the ranks
  // and every rank gets every score, so all of them take the same next step.
  std::unique_ptr<saa::cluster::Session> mpi;
  if (LaunchedByMpi()) mpi = std::make_unique<saa::cluster::Session>();
  const AbandonOnError guard{mpi.get()};
  speaks = !mpi || mpi->rank() == 0;
#else
  if (LaunchedByMpi()) {
    throw saa::engine::InputError("this saa was built without MPI: rebuild with libopenmpi-dev installed to run saa estimate under mpirun");
  }
#endif
  if (speaks) CheckDistinctOutputs({{"--out", a.out}, {"--journal", a.campaign.journal}});
  const saa::sampler::CampaignConfig c = LoadCampaign(a.campaign);
  a.options.seed = c.seed;  // one seed: the model's noise and the estimator's draws
  std::unique_ptr<saa::reports::OutputFile> report;
  if (speaks) report = std::make_unique<saa::reports::OutputFile>(a.out);  // before any work: an unwritable report fails now
  // Rank 0 alone keeps the journal; it is read whole (every line checked) before any run.
  std::unique_ptr<saa::reports::EstimateJournal> journal;
  if (speaks && !a.campaign.journal.empty()) {
    journal = std::make_unique<saa::reports::EstimateJournal>(
        a.campaign.journal, saa::reports::EstimateJournalHeader(c, a.avoider, a.options), a.campaign.resume,
        [&](const std::string& text, std::uint64_t k) { saa::reports::CheckEstimateRunText(text, a.avoider, k); });
    for (const std::string& w : journal->warnings()) std::fprintf(stderr, "saa: warning: %s\n", w.c_str());
  }
  const int threads = a.campaign.threads > 0 ? a.campaign.threads : omp_get_max_threads();
#ifdef SAA_WITH_MPI
  if (mpi) {
    runner = [&](std::uint64_t n, const auto& task, const std::vector<std::string>& known) {
      return saa::cluster::RunBatch(*mpi, threads, n, task, known);
    };
  }
#endif
  if (speaks) a.options.progress = [](const std::string& line) { std::fprintf(stderr, "estimate: %s\n", line.c_str()); };
  if (speaks) {
    Out(Format("estimate: P(collision) for %s by %s, target relative error %.3g, at most %llu runs, seed %llu, %s perception, "
               "%d thread(s)%s\n",
               a.avoider.c_str(), a.options.method.c_str(), a.options.relative_error,
               static_cast<unsigned long long>(a.options.max_runs), static_cast<unsigned long long>(c.seed),
               std::string(saa::engine::ToString(c.base.perception.mode)).c_str(), threads,
#ifdef SAA_WITH_MPI
               mpi ? Format(" per rank, %d MPI rank(s)", mpi->size()).c_str() :
#endif
                   ""));
  }
  if (journal && journal->journaled_batches() > 0) {
    Out(Format("journal: %llu runs in %llu batches from %s\n", static_cast<unsigned long long>(journal->journaled_runs()),
               static_cast<unsigned long long>(journal->journaled_batches()), a.campaign.journal.c_str()));
  }
  saa::reports::EstimateRunOptions run;
  run.threads = threads;
  run.runner = runner;
  run.journal = journal.get();
  // On one process the first signal stops at the next batch, the journal whole; under MPI
  // every rank quits at once (the journal is whole then too: each batch is one write).
  if (!runner) {
    run.cancel = &g_stop;
    g_stopping = kEstimateStopping, g_stopping_size = sizeof kEstimateStopping - 1;
    InstallHandlers(OnStopSignal);
  }
  saa::reports::EncounterEstimate r;
  try {
    r = saa::reports::EstimateCollisionRate(c, a.avoider, a.options, run);
  } catch (const saa::reports::EstimateInterrupted&) {
    // No report: an estimate cut short is not an estimate of p. What was flown is journaled.
    if (journal) {
      Out(Format("estimate: stopped before it finished, so no report was written; %llu runs in %llu batches are in the "
                 "journal\nresume with: %s\n",
                 static_cast<unsigned long long>(journal->journaled_runs()),
                 static_cast<unsigned long long>(journal->journaled_batches()), ResumeCommand(argv).c_str()));
    } else {
      Out("estimate: stopped before it finished, so no report was written; add --journal FILE to make an estimate "
          "resumable\n");
    }
    std::fprintf(stderr, "saa: interrupted by %s\n", g_signal == SIGTERM ? "SIGTERM" : "SIGINT");
    return 128 + static_cast<int>(g_signal);
  }
  if (!speaks) return 0;
  const nlohmann::ordered_json j = saa::reports::EstimateReportJson(c, a.avoider, a.options, r);
  for (const auto& w : j["warnings"]) std::fprintf(stderr, "saa: warning: %s\n", w.get<std::string>().c_str());
  const saa::sampler::Estimate& e = r.estimate;
  Out(Format("p = %.4g  95%% CI [%.4g, %.4g]  relative error %.3f%s  (%s, %llu runs, %llu failures)\n", e.p, e.ci_lo, e.ci_hi,
             e.relative_error, e.target_reached ? "" : " (target not reached)", e.method.c_str(),
             static_cast<unsigned long long>(e.runs), static_cast<unsigned long long>(e.failures)));
  if (!e.worst.empty()) {
    const double low = e.worst.front().score;
    Out(Format("lowest score: %s (run %llu)\n", std::isfinite(low) ? Format("%.3f m", low).c_str() : "a run that diverged or failed",
               static_cast<unsigned long long>(e.worst.front().run)));
  }
  const std::uint64_t flown = e.runs - std::min(e.runs, r.journaled_runs);
  Out(Format("%llu runs (%llu from the journal) in %.1f s wall: %.1f runs/s, %.0fx real time\n",
             static_cast<unsigned long long>(e.runs), static_cast<unsigned long long>(r.journaled_runs), r.wall_time_s,
             static_cast<double>(flown) / r.wall_time_s, r.flown_simulated_s / r.wall_time_s));
  report->Write(j.dump(2) + "\n");
  report->Commit();
  Out(Format("report: %s\n", a.out.c_str()));
  return 0;
}

struct FalsifyArgs {
  CampaignArgs campaign;
  std::string avoider, differential, out = "saa_falsify.json";
  saa::reports::FalsifySearch search;
};

int Falsify(FalsifyArgs a) {
  if (a.avoider.empty() == a.differential.empty()) {
    throw saa::engine::ConfigError("give --avoider NAME or --differential A,B (one of them)");
  }
  a.search.differential = !a.differential.empty();
  a.search.avoiders = a.search.differential ? SplitCommas(a.differential) : std::vector<std::string>{a.avoider};
  if (a.search.differential && (a.search.avoiders.size() != 2 || a.search.avoiders[0] == a.search.avoiders[1])) {
    throw saa::engine::ConfigError("--differential " + a.differential + ": must name two different avoiders, A,B");
  }
  if (!a.search.differential && a.avoider.find(',') != std::string::npos) {
    throw saa::engine::ConfigError("--avoider " + a.avoider + ": one avoider (compare two with --differential A,B)");
  }
  std::string joined;
  for (const std::string& n : a.search.avoiders) joined += (joined.empty() ? "" : ",") + n;
  a.campaign.avoiders = joined;
  const saa::sampler::CampaignConfig c = LoadCampaign(a.campaign);  // validates every avoider
  a.search.options.seed = c.seed;
  a.search.threads = a.campaign.threads > 0 ? a.campaign.threads : omp_get_max_threads();
  saa::reports::OutputFile report(a.out);  // before any work
  Out(Format("falsify: %s %s by %s, %llu evaluations in %d instance(s), seed %llu, %d thread(s)\n",
             a.search.differential ? "differential" : "avoider", joined.c_str(), a.search.options.method.c_str(),
             static_cast<unsigned long long>(a.search.options.budget), a.search.options.starts,
             static_cast<unsigned long long>(c.seed), a.search.threads));
  const saa::reports::EncounterFalsification r = saa::reports::FalsifyEncounters(c, a.search);
  const nlohmann::ordered_json j = saa::reports::FalsifyReportJson(c, a.search, r);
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
  Out(Format("%llu evaluations in %.1f s wall (%.0fx real time)\n", static_cast<unsigned long long>(r.result.runs),
             r.wall_time_s, r.simulated_s / r.wall_time_s));
  report.Write(j.dump(2) + "\n");
  report.Commit();
  Out(Format("report: %s\n", a.out.c_str()));
  return 0;
}

int GateEstimate(const nlohmann::json& report, const std::string& path, const std::string& avoider, double max_rate) {
  if (report.value("avoider", std::string()) != avoider) {
    throw saa::engine::InputError(path + ": an estimate for \"" + report.value("avoider", std::string()) + "\", not \"" +
                                  avoider + "\"");
  }
  const double upper = report["upper95"].get<double>();
  const bool pass = upper <= max_rate && report["p"].is_number();
  Out(Format("gate %s: %s: p = %.4g by %s in %llu runs, one-sided 95%% upper bound %.5g %s %.5g%s\n", pass ? "PASS" : "FAIL",
             avoider.c_str(), report["p"].is_number() ? report["p"].get<double>() : NAN,
             report["method"].get<std::string>().c_str(), static_cast<unsigned long long>(report["runs"].get<std::uint64_t>()),
             upper, upper <= max_rate ? "<=" : ">", max_rate, report["reliable"].get<bool>() ? "" : " (the estimate warns: see it)"));
  return pass ? 0 : 1;
}

int Gate(const std::string& path, const std::string& avoider, double max_rate, double confidence) {
  const nlohmann::json any = saa::engine::ReadJsonFile(path, saa::engine::kReportLimits);
  if (any.is_object() && any.value("schema", std::string()) == "saa.estimate") {
    saa::reports::CheckEstimateReport(any, path);
    if (confidence != 0.95) throw saa::engine::InputError("--confidence: an estimate report carries its 95 % bound only");
    return GateEstimate(any, path, avoider, max_rate);
  }
  const nlohmann::json report = saa::reports::ReadReport(path);
  const nlohmann::json& a = AvoiderOf(report, avoider, path);
  const auto n = a["runs"].get<std::uint64_t>() - a["errors"].get<std::uint64_t>();
  const auto k = a["collisions"].get<std::uint64_t>();
  const double upper = saa::reports::ClopperPearsonUpper(k, n, confidence);
  const bool pass = upper <= max_rate;
  Out(Format("gate %s: %s: %llu collision(s) in %llu runs, one-sided %.0f%% upper bound %.5f %s %.5f\n", pass ? "PASS" : "FAIL",
             avoider.c_str(), static_cast<unsigned long long>(k), static_cast<unsigned long long>(n), 100 * confidence, upper,
             pass ? "<=" : ">", max_rate));
  return pass ? 0 : 1;
}

int Compare(const std::string& base_path, const std::string& new_path, const std::string& avoider, std::string base_avoider,
            double alpha, bool require_better) {
  if (base_avoider.empty()) base_avoider = avoider;
  const nlohmann::json base = saa::reports::ReadReport(base_path), fresh = saa::reports::ReadReport(new_path);
  const nlohmann::json& a0 = AvoiderOf(base, base_avoider, base_path);
  const nlohmann::json& a1 = AvoiderOf(fresh, avoider, new_path);
  // Paired: the same encounters (two shards of one campaign hold as many encounters, not the same).
  const auto covered = [](const nlohmann::json& r) {
    return r.contains("covered_ranges") ? r["covered_ranges"] : nlohmann::json::array({r["encounters_covered"]});
  };
  const bool paired = base["campaign_hash"] == fresh["campaign_hash"] && base["seed"] == fresh["seed"] &&
                      base["first_encounter"] == fresh["first_encounter"] && base["encounters"] == fresh["encounters"] &&
                      covered(base) == covered(fresh);
  double p_worse, p_better;
  std::string how;
  if (paired) {
    // Exact McNemar on the discordant encounters.
    const auto c0 = a0["collided_encounters"].get<std::vector<std::uint64_t>>();
    const auto c1 = a1["collided_encounters"].get<std::vector<std::uint64_t>>();
    std::uint64_t only_base = 0, only_new = 0;
    for (std::uint64_t k : c0) only_base += std::find(c1.begin(), c1.end(), k) == c1.end();
    for (std::uint64_t k : c1) only_new += std::find(c0.begin(), c0.end(), k) == c0.end();
    p_worse = saa::reports::McNemarOneSidedP(only_base, only_new);
    p_better = saa::reports::McNemarOneSidedP(only_new, only_base);
    how = "paired, exact McNemar: " + std::to_string(only_base) + " encounter(s) collide only in BASE, " +
          std::to_string(only_new) + " only in NEW";
  } else {
    const auto n0 = a0["runs"].get<std::uint64_t>() - a0["errors"].get<std::uint64_t>();
    const auto n1 = a1["runs"].get<std::uint64_t>() - a1["errors"].get<std::uint64_t>();
    const auto k0 = a0["collisions"].get<std::uint64_t>(), k1 = a1["collisions"].get<std::uint64_t>();
    p_worse = saa::reports::TwoProportionOneSidedP(k0, n0, k1, n1);
    p_better = saa::reports::TwoProportionOneSidedP(k1, n1, k0, n0);
    how = "unpaired, two-proportion z-test: " + std::to_string(k0) + "/" + std::to_string(n0) + " vs " + std::to_string(k1) +
          "/" + std::to_string(n1);
  }
  const bool worse = p_worse < alpha, better = p_better < alpha;
  const bool fail = worse || (require_better && !better);
  Out(Format("compare %s: %s (BASE %s) vs %s (NEW %s); %s; p(NEW worse) = %.4g, p(NEW better) = %.4g, alpha %.3g\n",
             fail ? "FAIL" : "PASS", base_avoider.c_str(), base_path.c_str(), avoider.c_str(), new_path.c_str(), how.c_str(),
             p_worse, p_better, alpha));
  return fail ? 1 : 0;
}

// saa check-avoider: the contract, one line per property; exit 1 on any failure.
int CheckAvoider(const std::string& name, const std::string& config_path, const std::string& json_path) {
  const saa::engine::Config config = config_path.empty() ? saa::engine::Config{} : saa::engine::LoadConfig(config_path);
  if (!saa::avoiders::FindAvoider(name)) {
    std::string valid;
    for (const std::string& n : saa::avoiders::AvoiderNames()) valid += (valid.empty() ? "" : ", ") + n;
    throw saa::engine::ConfigError("check-avoider " + name + ": unknown avoider; registered: " + valid +
                                   " (load a plugin's with --plugin LIB.so)");
  }
  saa::engine::Config named = config;  // its section checked before any work, errors naming the file
  named.avoider.name = name;
  saa::avoiders::ValidateAvoiderConfig(named, config_path.empty() ? "built-in default" : config_path);
  std::unique_ptr<saa::reports::OutputFile> json_file;
  if (!json_path.empty()) json_file = std::make_unique<saa::reports::OutputFile>(json_path);  // before any work
  const saa::avoiders::PluginInfo* plugin = saa::avoiders::PluginOfAvoider(name);
  Out(Format("check-avoider: %s (%s)\n", name.c_str(),
             plugin ? Format("plugin \"%s\", %s, sha256 %s", plugin->name.c_str(), plugin->path.c_str(), plugin->sha256.c_str()).c_str()
                    : "built in"));
  const saa::avoiders::Conformance c = saa::avoiders::CheckAvoider(name, config);
  int failed = 0;
  nlohmann::ordered_json properties = nlohmann::ordered_json::array();
  for (const saa::avoiders::PropertyVerdict& p : c.properties) {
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
    nlohmann::ordered_json j = {{"schema", "saa.check_avoider"}, {"version", 1}, {"tool_version", saa::reports::ToolVersion()},
                                {"avoider", name}, {"passed", failed == 0}, {"properties", properties}};
    j["plugins"] = saa::reports::PluginsJson({name});
    json_file->Write(j.dump(2) + "\n");
    json_file->Commit();
  }
  return failed == 0 ? 0 : 1;
}

// The options saa estimate and saa falsify share: the model's config, the seed, the threads and
// the perception.
void AddModelOptions(CLI::App* app, CampaignArgs& a, const std::string& seed_doc) {
  app->add_option("CONFIG", a.config, "Campaign config (its encounter model); default: the built-in default")
      ->check(CLI::ExistingFile);
  app->add_option_function<std::uint64_t>("--seed", [&a](std::uint64_t v) { a.seed = v, a.has_seed = true; }, seed_doc);
  app->add_option("--threads", a.threads, "Worker threads (default: all cores)")->check(CLI::Range(1, 1024));
  app->add_option("--perception", a.perception, "lidar or ground_truth")->check(CLI::IsMember({"lidar", "ground_truth"}));
}

}  // namespace

int main(int argc, char** argv) {
  // A closed pipe on stdout or a FIFO is a write error (EPIPE) reported like any other.
  std::signal(SIGPIPE, SIG_IGN);
  InstallHandlers(OnQuitSignal);
  const std::vector<std::string> args(argv, argv + argc);
  CLI::App app{"saa " + saa::reports::ToolVersion() +
               ": how safe is a sense-and-avoid system? Simulates a piloted quadrotor's encounters."};
  app.require_subcommand(1);
  std::string version = saa::reports::VersionText();
  version.pop_back();  // CLI11 adds the newline
  app.set_version_flag("--version", version);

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
  FigureArgs replay_figures, report_figures;
  const auto add_figure_options = [](CLI::App* sub, FigureArgs& f) {
    sub->add_option("--html", f.html, "Write a self-contained page of figures here (HTML, written atomically)");
    sub->add_option("--figures", f.dir, "Also write every figure as PNG and SVG into this directory (needs Chromium)");
    sub->add_option("--format", f.formats, "Formats for --figures: png, svg or png,svg (default)");
    sub->add_option("--scale", f.scale, "PNG pixels per CSS pixel (default 2)")->check(CLI::Range(0.25, 8.0));
  };
  add_figure_options(replay, replay_figures);

  std::string report_path;
  saa::pages::ReportPageOptions report_options;
  CLI::App* report = app.add_subcommand("report", "Draw a campaign or estimate report as a page (and figures)");
  report->add_option("REPORT", report_path, "Campaign report (saa.report) or estimate report (saa.estimate)")
      ->required()
      ->check(CLI::ExistingFile);
  add_figure_options(report, report_figures);
  report->add_option("--records", report_options.records_path, "The campaign's --records file: rank every encounter by min R_d")
      ->check(CLI::ExistingFile);
  report->add_option("--replays", report_options.replays, "Worst encounters per avoider flown again and drawn (default 2)")
      ->check(CLI::Range(0, 100));
  report->add_option("--list", report_options.listed, "Worst encounters listed per avoider (default 10)")->check(CLI::Range(0, 10000));

  std::string validate_path;
  CLI::App* validate = app.add_subcommand("validate", "Check a config file; exit 2 if it breaks a rule");
  validate->add_option("FILE", validate_path, "Config to check")->required();

  CLI::App* defaults = app.add_subcommand("defaults", "Print the complete default config as JSON");
  bool defaults_markdown = false, defaults_schema = false;
  defaults->add_flag("--markdown", defaults_markdown, "Print the config reference (docs/config.md) instead");
  defaults->add_flag("--schema", defaults_schema, "Print the config's JSON Schema (docs/schemas/config.schema.json) instead")
      ->excludes("--markdown");

  CampaignArgs ca;
  CLI::App* campaign = app.add_subcommand("campaign", "Fly every avoider through many sampled encounters; report");
  campaign->add_option("CONFIG", ca.config, "Campaign config; default: the built-in default campaign")->check(CLI::ExistingFile);
  campaign->add_option("--encounters", ca.encounters, "Number of encounters")->check(CLI::PositiveNumber);
  campaign->add_option_function<std::uint64_t>(
      "--first", [&](std::uint64_t v) { ca.first = v, ca.has_first = true; }, "First encounter index (run any range alone)");
  campaign->add_option_function<std::uint64_t>(
      "--seed", [&](std::uint64_t v) { ca.seed = v, ca.has_seed = true; }, "Campaign seed");
  campaign->add_option("--avoiders", ca.avoiders, "Comma-separated avoiders (" + avoider_names + ")");
  campaign->add_option("--perception", ca.perception, "lidar or ground_truth")->check(CLI::IsMember({"lidar", "ground_truth"}));
  campaign->add_option("--threads", ca.threads, "Worker threads (default: all cores)")->check(CLI::Range(1, 1024));
  campaign->add_option("--out", ca.out, "Report file (JSON, written atomically)");
  campaign->add_option("--records", ca.records, "Per-encounter records (JSON lines)");
  campaign->add_option("--journal", ca.journal, "Append finished blocks here, for --resume");
  campaign->add_flag("--resume", ca.resume, "Continue the campaign in --journal")->needs("--journal");
  campaign->add_option("--stop-after", ca.stop_after, "Run at most this many new encounters now (resume later)");
  campaign->add_option("--shard", ca.shard,
                       "Run only part I of N (I/N, from 0; :interleaved blocks, the default, or :contiguous) and write a "
                       "partial report for saa merge");

  std::vector<std::string> merge_parts;
  std::string merge_out = "saa_report.json";
  bool merge_partial = false;
  CLI::App* merge = app.add_subcommand("merge", "Combine the reports of disjoint parts of one campaign into its report");
  merge->add_option("PART", merge_parts, "Reports of shards or encounter ranges of one campaign")->required()->check(CLI::ExistingFile);
  merge->add_option("--out", merge_out, "Merged report (JSON, written atomically)");
  merge->add_flag("--allow-partial", merge_partial, "Merge even when encounters are missing; the report is marked incomplete");

  std::string sample_path;
  std::uint64_t sample_k = 0;
  CLI::App* sample = app.add_subcommand("sample", "Print encounter K of a campaign as a replayable config");
  sample->add_option("CONFIG", sample_path, "Campaign config, or a campaign report (its config); default: the built-in default campaign")->check(CLI::ExistingFile);
  sample->add_option("--encounter", sample_k, "Encounter index")->required();

  EstimateArgs ea;
  CLI::App* estimate = app.add_subcommand("estimate", "Estimate an avoider's collision probability per encounter (rare events)");
  AddModelOptions(estimate, ea.campaign, "Seed of the noise and the estimator");
  estimate->add_option("--avoider", ea.avoider, "Avoider (" + avoider_names + ")")->required();
  estimate->add_option("--method", ea.options.method, "mc (naive Monte Carlo), ce (cross-entropy importance sampling) or ams "
                                                      "(adaptive multilevel splitting)")
      ->check(CLI::IsMember({"mc", "ce", "ams"}));
  estimate->add_option("--relative-error", ea.options.relative_error, "Stop at this relative error (default 0.2)")
      ->check(CLI::Range(1e-6, 10.0));
  estimate->add_option("--max-runs", ea.options.max_runs, "Stop after this many runs in all (default 100000)")
      ->check(CLI::Range(std::uint64_t{1}, saa::sampler::kMaxEncounters));
  estimate->add_option("--out", ea.out, "Report file (JSON, written atomically; default saa_estimate.json)");
  estimate->add_option("--journal", ea.campaign.journal, "Append every scored batch here, for --resume");
  estimate->add_flag("--resume", ea.campaign.resume, "Continue the estimate in --journal (the same config and options)")
      ->needs("--journal");
  estimate->add_option("--keep", ea.options.keep_worst, "Keep this many lowest-scoring runs (default 10)")->check(CLI::Range(0, 10000));
  estimate->add_option("--ce-samples", ea.options.ce_samples, "Runs per cross-entropy stage (default 1000)")
      ->check(CLI::Range(10, 10000000));
  estimate->add_option("--particles", ea.options.ams_particles, "Splitting particles (default 200)")->check(CLI::Range(2, 10000000));
  estimate->add_option("--kill", ea.options.ams_kill, "Particles killed per splitting level (default 20)")
      ->check(CLI::Range(1, 10000000));
  estimate->add_option("--moves", ea.options.ams_moves, "Metropolis-Hastings moves per clone and level (default 5)")
      ->check(CLI::Range(1, 1000));

  FalsifyArgs fa;
  CLI::App* falsify = app.add_subcommand("falsify", "Search the encounter model for the worst encounters of an avoider");
  AddModelOptions(falsify, fa.campaign, "Seed of the search");
  falsify->add_option("--avoider", fa.avoider, "Avoider whose lowest min R_d to find (" + avoider_names + ")");
  falsify->add_option("--differential", fa.differential, "A,B: encounters where A collides and B passes clearest");
  falsify->add_option("--method", fa.search.options.method, "crs2, isres, mlsl, direct (NLopt) or random (draws from p)")
      ->check(CLI::IsMember({"crs2", "isres", "mlsl", "direct", "random"}));
  falsify->add_option("--budget", fa.search.options.budget, "Evaluations in all (default 2000)")
      ->check(CLI::Range(std::uint64_t{1}, saa::sampler::kMaxEncounters));
  falsify->add_option("--starts", fa.search.options.starts, "Independent search instances, run in parallel (default 4)")
      ->check(CLI::Range(1, 4096));
  falsify->add_option("--out", fa.out, "Report file (JSON, written atomically; default saa_falsify.json)");
  falsify->add_option("--keep", fa.search.options.keep, "Keep this many worst encounters (default 10)")->check(CLI::Range(0, 10000));
  falsify->add_option("--min-log-density", fa.search.options.min_log_density,
                      "Penalise encounters below this log p(x), to stay among plausible ones");
  falsify->add_option("--density-penalty", fa.search.options.density_penalty, "Metres of score per nat below it (default 0.5)")
      ->check(CLI::Range(0.0, 1e6));

  std::string check_name, check_config, check_json;
  CLI::App* check = app.add_subcommand("check-avoider", "Check an avoider against the avoider contract; exit 1 on any failure");
  check->add_option("NAME", check_name, "Registered avoider (a plugin's: with --plugin LIB.so)")->required();
  check->add_option("CONFIG", check_config, "Config whose /avoider/NAME section sets it up; default: its defaults")
      ->check(CLI::ExistingFile);
  check->add_option("--json", check_json, "Also write the verdicts here (JSON, written atomically)");

  // Avoider plugins: loaded after parsing, before anything else runs.
  std::vector<std::string> plugins;
  for (CLI::App* sub : {replay, report, validate, defaults, campaign, sample, estimate, falsify, check}) {
    sub->add_option("--plugin", plugins, "Load avoiders from this plugin (LIB.so; repeatable)")->take_all()->allow_extra_args(false);
  }

  std::string gate_path, gate_avoider;
  double gate_max = 0.0, gate_confidence = 0.95;
  CLI::App* gate = app.add_subcommand("gate", "Exit 1 unless an avoider's collision rate is provably low enough");
  gate->add_option("REPORT", gate_path, "Campaign report, or estimate report (gated on its 95% upper bound)")->required()->check(CLI::ExistingFile);
  gate->add_option("--avoider", gate_avoider, "Avoider to gate")->required();
  gate->add_option("--max-collision-rate", gate_max, "Largest acceptable collision rate")
      ->required()
      ->check(CLI::Range(0.0, 1.0));
  gate->add_option("--confidence", gate_confidence, "One-sided confidence of the Clopper-Pearson bound")
      ->check(CLI::Range(0.5, 0.999999));

  std::string cmp_base, cmp_new, cmp_avoider = "guidance", cmp_base_avoider;
  double cmp_alpha = 0.05;
  bool cmp_better = false;
  CLI::App* compare = app.add_subcommand("compare", "Exit 1 when NEW is significantly worse than BASE");
  compare->add_option("BASE", cmp_base, "Baseline report")->required()->check(CLI::ExistingFile);
  compare->add_option("NEW", cmp_new, "New report (may be the same file)")->required()->check(CLI::ExistingFile);
  compare->add_option("--avoider", cmp_avoider, "Avoider in NEW (default guidance)");
  compare->add_option("--base-avoider", cmp_base_avoider, "Avoider in BASE (default: the same)");
  compare->add_option("--alpha", cmp_alpha, "Significance level")->check(CLI::Range(1e-9, 0.5));
  compare->add_flag("--require-better", cmp_better, "Also fail unless NEW is significantly better");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }

  try {
    for (const std::string& p : plugins) saa::avoiders::LoadPlugin(p);
    if (LaunchedByMpi() && !*campaign && !*estimate) {
      throw saa::engine::InputError("only saa campaign and saa estimate run under mpirun (every rank would run this command alone)");
    }
    if (*check) return CheckAvoider(check_name, check_config, check_json);
    if (*replay) return Replay(config_path, overrides, trace_path, json_path, replay_figures);
    if (*report) return Report(report_path, report_figures, report_options);
    if (*validate) {
      // A campaign file has a "campaign" section; anything else is a scenario config.
      const nlohmann::json probe = saa::engine::ReadConfigJson(validate_path);
      if (probe.is_object() && probe.contains("campaign")) {
        CampaignArgs va;
        va.config = validate_path;
        const saa::sampler::CampaignConfig cc = LoadCampaign(va);
        saa::engine::Config typical = cc.base;
        typical.scenario.duration_s = cc.distribution.duration_s;
        Out(Format("%s: ok (campaign of %llu encounters, %zu avoider(s))\n", validate_path.c_str(),
                   static_cast<unsigned long long>(cc.encounters), cc.avoiders.size()) +
            CostLine(typical, cc.avoiders, cc.encounters));
        return 0;
      }
      const saa::engine::Config c = Load(validate_path, {});
      Out(Format("%s: ok (%zu object(s), %.3g s, attitude frame %s)\n", validate_path.c_str(), c.scenario.objects.size(),
                 c.scenario.duration_s, std::string(saa::engine::ToString(c.control.attitude_frame)).c_str()) +
          CostLine(c, {c.avoider.name}, 1));
      return 0;
    }
    if (*campaign) return Campaign(ca, args);
    if (*merge) return Merge(merge_parts, merge_out, merge_partial);
    if (*sample) {
      CampaignArgs sa;
      sa.config = sample_path;
      // A campaign report holds its campaign's config: its encounters can be drawn from it.
      const nlohmann::json probe =
          sample_path.empty() ? nlohmann::json() : saa::engine::ReadJsonFile(sample_path, saa::engine::kReportLimits);
      const bool from_report = probe.is_object() && probe.value("schema", std::string()) == "saa.report";
      if (from_report) saa::reports::CheckReport(probe, sample_path);
      const saa::sampler::CampaignConfig c =
          from_report ? saa::sampler::CampaignFromJson(probe["config"], sample_path + " /config") : LoadCampaign(sa);
      const nlohmann::ordered_json j = saa::reports::EncounterConfigJson(
          c, saa::sampler::DrawEncounter(c, sample_k), sample_k,
          "encounter " + std::to_string(sample_k) + " of campaign " + saa::reports::CampaignHash(c) + " (seed " +
              std::to_string(c.seed) + "); replay with saa replay FILE --avoider NAME");
      Out(j.dump(2) + "\n");
      return 0;
    }
    if (*gate) return Gate(gate_path, gate_avoider, gate_max, gate_confidence);
    if (*falsify) return Falsify(fa);
    if (*estimate) {
      if (ea.options.ams_kill >= ea.options.ams_particles) {
        throw saa::engine::ConfigError("--kill " + std::to_string(ea.options.ams_kill) + ": must be less than --particles " +
                                       std::to_string(ea.options.ams_particles));
      }
      return Estimate(ea, args);
    }
    if (*compare) return Compare(cmp_base, cmp_new, cmp_avoider, cmp_base_avoider, cmp_alpha, cmp_better);
    if (*defaults && defaults_markdown) {
      Out(saa::reports::ConfigReferenceMarkdown());
      return 0;
    }
    if (*defaults && defaults_schema) {
      Out(saa::reports::ConfigSchema().dump(2) + "\n");
      return 0;
    }
    if (*defaults) {
      nlohmann::ordered_json j = saa::engine::ConfigToJson(saa::engine::Config{});
      const nlohmann::ordered_json sections = saa::avoiders::AvoiderDefaults();  // outlives the loop
      for (const auto& [name, section] : sections.items()) j["avoider"][name] = section;
      Out(j.dump(2) + "\n");
      return 0;
    }
  } catch (const saa::engine::ConfigError& e) {
    std::fprintf(stderr, "saa: config error: %s\n", e.what());
    return kExitBadInput;
  } catch (const saa::engine::InputError& e) {
    std::fprintf(stderr, "saa: error: %s\n", e.what());
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "saa: error: %s\n", e.what());
    return kExitFailure;
  }
  return kExitBadInput;
}
