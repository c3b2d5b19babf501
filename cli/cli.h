#pragma once

// The pieces every subcommand of `saa` shares: output, signals, loading configs, outputs that
// must not collide, figures, MPI ranks, and the table of subcommands main() dispatches to.
// Exit codes: 0 success; 1 a verdict that failed (a gate, a comparison, an avoider check), so CI
// can tell a failed verdict from trouble; 2 bad input (usage, config, report or journal)
// detected before any work; 3 a run-time failure (e.g. a file that cannot be written); 128 + N
// for a run stopped by signal N (130 for SIGINT, 143 for SIGTERM).

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "engine/config.h"
#include "pages/export.h"
#include "pages/page.h"
#include "reports/text.h"
#include "runner/campaign.h"
#include "runner/executor.h"
#include "runner/output_file.h"
#include "sampler/sampler.h"

namespace saa::cli {

inline constexpr int kExitVerdict = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitFailure = 3;

/// Writes to stdout, every write checked: a full disk or a closed pipe is an error, never exit 0.
void Out(std::string_view s);
using reports::Format;
std::vector<std::string> SplitCommas(const std::string& s);
std::string JoinCommas(const std::vector<std::string>& items);

// Signals. Every command quits at once on SIGINT or SIGTERM, leaving no temporary file behind,
// unless it installs a stopping handler: then the first signal sets StopRequested() (the runner
// finishes the journal), a second quits at once.
enum class Stopping { kCampaign, kEstimate };
void InstallQuitHandlers();
void InstallStopHandlers(Stopping what);
/// An MPI worker rank stops flying on SIGINT or SIGTERM (mpirun forwards them), quietly.
void InstallWorkerHandlers();
const std::atomic<bool>* StopFlag();
bool StopRequested();
/// 128 + the signal that stopped the run, after saying which on stderr (unless quiet).
int ExitForSignal(bool quiet = false);

/// Progress on stderr: a bar on a terminal, a line per tenth of the work otherwise ("COMMAND:
/// DONE/TOTAL UNIT, …").
std::function<void(std::uint64_t, std::uint64_t)> ProgressPrinter(const std::string& command, const std::string& unit);

/// The exact command line that resumes this run from its journal, for the user to copy.
std::string ResumeCommand(const std::vector<std::string>& argv);

using runner::CheckDistinctOutputs;

/// A scenario config as every command sees it: the file (or the built-in default), command-line
/// overrides, then the avoider section validated, all before any work.
struct Overrides {
  std::string avoider, perception;
};
engine::Config Load(const std::string& path, const Overrides& o);

/// The options of a campaign and of the commands that fly its encounter model.
struct CampaignArgs {
  std::string config, out = "saa_report.json", records, journal, avoiders, perception, shard;
  std::uint64_t encounters = 0, first = 0, seed = 0, stop_after = 0;
  bool has_first = false, has_seed = false, resume = false, allow_other_build = false;
  int threads = 0;
  /// --threads, or every core.
  int Threads() const;
};
/// The campaign as it will run: file (or built-in default), overrides, every avoider validated.
sampler::CampaignConfig LoadCampaign(const CampaignArgs& a);
/// The options estimate and falsify share: the model's config, the seed, the threads and the
/// perception.
void AddModelOptions(CLI::App* app, CampaignArgs& a, const std::string& seed_doc);

/// What a page command draws besides its HTML: static figures in a directory.
struct FigureArgs {
  std::string html, dir, formats = "png,svg";
  double scale = 2.0;
};
void AddFigureOptions(CLI::App* sub, FigureArgs& f);
/// Checks the figure options before any work: the directory, the formats, the browser.
pages::ExportOptions CheckFigureArgs(const FigureArgs& f);
/// Exports the page's figures to f.dir, if given. False when a signal stopped the export (the
/// browser and its temporary profile are gone): exit with ExitForSignal().
[[nodiscard]] bool WriteFigures(const pages::Page& page, const FigureArgs& f, const pages::ExportOptions& o);

/// MPI ranks, when mpirun (or mpiexec, srun) started this process; nothing otherwise. Only
/// campaign and estimate run under mpirun. An error on one rank abandons the session (it must
/// not wait in MPI_Finalize for ranks that will never get there): the rank exits non-zero and
/// mpirun ends the job.
class Ranks {
 public:
  /// `command` names the subcommand in the error a build without MPI gives under mpirun.
  explicit Ranks(const std::string& command);
  ~Ranks();
  Ranks(const Ranks&) = delete;
  Ranks& operator=(const Ranks&) = delete;
  bool active() const;
  int rank() const;
  int size() const;
  /// Rank 0, or no MPI: the process that prints and writes files.
  bool speaks() const { return rank() == 0; }
  /// The executor that spreads batches and blocks over the ranks (null without MPI); made once.
  runner::Executor* Executor(int threads, const std::atomic<bool>* cancel);
  /// Rank 0 of a campaign: waits for every worker's hello.
  void Greet(const sampler::CampaignConfig& c);
  /// A worker rank of a campaign: flies what rank 0 assigns; the exit code.
  int Serve(const sampler::CampaignConfig& c, int threads);
  /// Rank 0 after a campaign: stops the workers; the line that says who flew what.
  std::string Finish(bool cancelled);

 private:
  struct State;
  std::unique_ptr<State> s_;
};
/// True when mpirun, mpiexec or srun started this process as an MPI rank.
bool LaunchedByMpi();

/// One subcommand: its options (held by `run`) and what it does once parsed.
struct Command {
  Command(CLI::App* sub, std::function<int()> body) : app(sub), run(std::move(body)) {}
  CLI::App* app = nullptr;
  std::function<int()> run;
  bool plugins = true;  ///< takes --plugin
  bool mpi = false;     ///< runs under mpirun
  std::string exits;    ///< its own exit codes, beside every command's (the command reference)
};

// The subcommands, each adding itself to `app`. `argv` is the whole command line, for the
// resume command a stopped run prints.
Command AddReplay(CLI::App& app);
Command AddReport(CLI::App& app);
Command AddValidate(CLI::App& app);
Command AddDefaults(CLI::App& app);
Command AddCampaign(CLI::App& app, const std::vector<std::string>& argv);
Command AddMerge(CLI::App& app);
Command AddSweep(CLI::App& app, const std::vector<std::string>& argv);
Command AddSample(CLI::App& app);
Command AddEstimate(CLI::App& app, const std::vector<std::string>& argv);
Command AddFalsify(CLI::App& app);
Command AddCheckAvoider(CLI::App& app);
Command AddGate(CLI::App& app);
Command AddCompare(CLI::App& app);

/// saa commands: lists `commands` (all of main()'s, this one among them), with --markdown as
/// the command reference docs/commands.md.
Command AddCommands(CLI::App& app, const std::vector<Command>& commands);

using runner::AvoiderNamesText;

}  // namespace saa::cli
