#include <omp.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "avoiders/avoider.h"
#include "cli/cli.h"
#include "runner/output_file.h"
#ifdef SAA_WITH_MPI
#include "runner/mpi.h"
#endif

namespace saa::cli {

void Out(std::string_view s) { runner::WriteAll(STDOUT_FILENO, s, "stdout"); }

std::vector<std::string> SplitCommas(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

std::string JoinCommas(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& x : items) out += (out.empty() ? "" : ",") + x;
  return out;
}

namespace {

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
    runner::RemoveTemporaryFilesFromSignalHandler();
    _exit(128 + sig);
  }
  g_signal = sig;
  g_stop.store(true);
  [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, g_stopping, g_stopping_size);
}

extern "C" void OnWorkerSignal(int sig) {
  g_signal = sig;
  g_stop.store(true);
}

extern "C" void OnQuitSignal(int sig) {
  runner::RemoveTemporaryFilesFromSignalHandler();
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

// An argument quoted for a POSIX shell.
std::string ShellQuote(const std::string& arg) {
  if (!arg.empty() &&
      arg.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-./=:,+@%") == std::string::npos) {
    return arg;
  }
  std::string out = "'";
  for (char c : arg) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

void InstallQuitHandlers() { InstallHandlers(OnQuitSignal); }

void InstallStopHandlers(Stopping what) {
  if (what == Stopping::kEstimate) {
    g_stopping = kEstimateStopping, g_stopping_size = sizeof kEstimateStopping - 1;
  } else {
    g_stopping = kCampaignStopping, g_stopping_size = sizeof kCampaignStopping - 1;
  }
  InstallHandlers(OnStopSignal);
}

void InstallWorkerHandlers() { InstallHandlers(OnWorkerSignal); }
const std::atomic<bool>* StopFlag() { return &g_stop; }
bool StopRequested() { return g_stop.load(); }

int ExitForSignal(bool quiet) {
  if (!quiet) std::fprintf(stderr, "saa: interrupted by %s\n", g_signal == SIGTERM ? "SIGTERM" : "SIGINT");
  return 128 + static_cast<int>(g_signal);
}

// Progress on stderr: a bar on a terminal, a line per tenth of the campaign otherwise.
std::function<void(std::uint64_t, std::uint64_t)> ProgressPrinter(const std::string& command, const std::string& unit) {
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const auto start = std::chrono::steady_clock::now();
  auto last_decile = std::make_shared<std::uint64_t>(0);
  return [=](std::uint64_t done, std::uint64_t total) {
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
               decile > *last_decile || done == total) {
      *last_decile = decile;
      std::fprintf(stderr, "%s: %llu/%llu %s, %.1f enc/s, ETA %.0f s\n", command.c_str(), static_cast<unsigned long long>(done),
                   static_cast<unsigned long long>(total), unit.c_str(), rate, eta);
    }
  };
}

std::string ResumeCommand(const std::vector<std::string>& argv) {
  std::string resume;
  for (const std::string& arg : argv) resume += (resume.empty() ? "" : " ") + ShellQuote(arg);
  if (std::find(argv.begin(), argv.end(), "--resume") == argv.end()) resume += " --resume";
  return resume;
}

engine::Config Load(const std::string& path, const Overrides& o) {
  return runner::ResolveScenario(path.empty() ? engine::Config{} : engine::LoadConfig(path),
                                 path.empty() ? "built-in default" : path, o.avoider, o.perception);
}

int CampaignArgs::Threads() const { return threads > 0 ? threads : omp_get_max_threads(); }

sampler::CampaignConfig LoadCampaign(const CampaignArgs& a) {
  runner::CampaignOverrides o;
  o.encounters = a.encounters;
  if (a.has_first) o.first = a.first;
  if (a.has_seed) o.seed = a.seed;
  if (!a.avoiders.empty()) o.avoiders = SplitCommas(a.avoiders);
  o.perception = a.perception;
  return runner::ResolveCampaign(a.config.empty() ? sampler::DefaultCampaign() : sampler::LoadCampaign(a.config),
                                 a.config.empty() ? "built-in default campaign" : a.config, o);
}

void AddModelOptions(CLI::App* app, CampaignArgs& a, const std::string& seed_doc) {
  app->add_option("CONFIG", a.config, "Campaign config (its encounter model); default: the built-in default")
      ->check(CLI::ExistingFile);
  app->add_option_function<std::uint64_t>(
      "--seed", [&a](std::uint64_t v) { a.seed = v, a.has_seed = true; }, seed_doc);
  app->add_option("--threads", a.threads, "Worker threads (default: all cores)")->check(CLI::Range(1, 1024));
  app->add_option("--perception", a.perception, "lidar or ground_truth (default: the config's; lidar in the built-in ones)")
      ->check(CLI::IsMember({"lidar", "ground_truth"}));
}

void AddFigureOptions(CLI::App* sub, FigureArgs& f) {
  sub->add_option("--html", f.html, "Write a self-contained page of figures here (HTML, written atomically)");
  sub->add_option("--figures", f.dir, "Also write every figure as PNG and SVG into this directory (needs Chromium)");
  sub->add_option("--format", f.formats, "Formats for --figures: png, svg or png,svg (default)");
  sub->add_option("--scale", f.scale, "PNG pixels per CSS pixel (default 2)")->check(CLI::Range(0.25, 8.0));
}

pages::ExportOptions CheckFigureArgs(const FigureArgs& f) {
  pages::ExportOptions o;
  o.png_scale = f.scale;
  o.formats = SplitCommas(f.formats);
  for (const std::string& format : o.formats) {
    if (format != "png" && format != "svg") throw engine::InputError("--format " + f.formats + ": png, svg or png,svg");
  }
  if (f.dir.empty()) return o;
  if (!std::filesystem::is_directory(f.dir)) throw engine::InputError("--figures " + f.dir + ": not a directory");
  pages::FindChromium();  // throws, saying how to install it
  return o;
}

bool WriteFigures(const pages::Page& page, const FigureArgs& f, const pages::ExportOptions& o) {
  if (f.dir.empty()) return true;
  const auto t0 = std::chrono::steady_clock::now();
  // A signal stops the browser, which ExportFigures then ends with its profile, instead of
  // ending saa at once and leaving both behind.
  pages::ExportOptions stoppable = o;
  stoppable.stop = StopFlag();
  std::vector<std::string> written;
  {
    InstallWorkerHandlers();
    struct QuitAgain {
      ~QuitAgain() { InstallQuitHandlers(); }
    } on_every_way_out;
    try {
      written = pages::ExportFigures(page, f.dir, stoppable);
    } catch (const pages::ExportInterrupted&) {
      return false;
    }
  }
  if (StopRequested()) return false;  // the figures are whole: each was written atomically
  std::string list;
  for (const std::string& w : written) list += "  " + w + "\n";
  Out(Format("figures: %zu files in %.1f s\n", written.size(),
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()) +
      list);
  return true;
}

bool LaunchedByMpi() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "MPI_LOCALNRANKS"}) {
    if (std::getenv(v) != nullptr) return true;
  }
  return false;
}

#ifdef SAA_WITH_MPI
struct Ranks::State {
  std::unique_ptr<runner::MpiSession> session;
  std::unique_ptr<runner::MpiExecutor> executor;
};

Ranks::Ranks(const std::string&) : s_(std::make_unique<State>()) {
  if (LaunchedByMpi()) s_->session = std::make_unique<runner::MpiSession>();
}

Ranks::~Ranks() {
  if (s_->session && std::uncaught_exceptions() > 0) s_->session->Abandon();
}

bool Ranks::active() const { return s_->session != nullptr; }
int Ranks::rank() const { return s_->session ? s_->session->rank() : 0; }
int Ranks::size() const { return s_->session ? s_->session->size() : 1; }

runner::Executor* Ranks::Executor(int threads, const std::atomic<bool>* cancel) {
  if (!s_->session) return nullptr;
  if (!s_->executor) s_->executor = std::make_unique<runner::MpiExecutor>(*s_->session, threads, cancel);
  return s_->executor.get();
}

void Ranks::Greet(const sampler::CampaignConfig& c) {
  if (s_->executor) s_->executor->Greet(c);
}

int Ranks::Serve(const sampler::CampaignConfig& c, int threads) {
  InstallWorkerHandlers();
  const int rc = static_cast<runner::MpiExecutor*>(Executor(threads, StopFlag()))->Serve(c);
  return rc < 0 ? ExitForSignal(/*quiet=*/true) : rc;  // rank 0 speaks for the job
}

std::string Ranks::Finish(bool cancelled) {
  if (!s_->executor) return "";
  const std::vector<std::uint64_t> flown = s_->executor->Finish(cancelled);
  std::string per_rank;
  for (std::size_t i = 0; i < flown.size(); ++i)
    per_rank += Format("%s%llu", i ? ", " : "", static_cast<unsigned long long>(flown[i]));
  return Format("mpi: blocks flown by rank 0..%zu: %s; rank 0 spent %.0f us per worker block\n", flown.size() - 1,
                per_rank.c_str(), s_->executor->overhead_per_block_us());
}
#else
struct Ranks::State {};

Ranks::Ranks(const std::string& command) : s_(std::make_unique<State>()) {
  if (LaunchedByMpi()) {
    throw engine::InputError("this saa was built without MPI, so under mpirun every rank would run saa " + command +
                             " alone: rebuild with libopenmpi-dev installed" +
                             (command == "campaign" ? ", or split the campaign with --shard I/N and saa merge" : ""));
  }
}
Ranks::~Ranks() = default;
bool Ranks::active() const { return false; }
int Ranks::rank() const { return 0; }
int Ranks::size() const { return 1; }
runner::Executor* Ranks::Executor(int, const std::atomic<bool>*) { return nullptr; }
void Ranks::Greet(const sampler::CampaignConfig&) {}
int Ranks::Serve(const sampler::CampaignConfig&, int) { return 0; }
std::string Ranks::Finish(bool) { return ""; }
#endif

}  // namespace saa::cli
