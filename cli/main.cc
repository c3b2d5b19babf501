// saa: the command-line front end. Each subcommand (cli/*.cc) parses its options and makes one
// call into the library; main() parses, loads plugins and dispatches. Exit codes: cli/cli.h.

#include <unistd.h>

// GCC 12 sees a null dereference in CLI11's string splitting once it is inlined here (a false
// positive: CLI11's headers are system headers, and the same code compiles cleanly elsewhere).
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <csignal>
#include <cstdio>

#include "avoiders/plugins.h"
#include "cli/cli.h"
#include "runner/versions.h"

namespace {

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
  _exit(saa::cli::kExitFailure);
}
#endif

// Runs the parsed subcommand, mapping what it throws to an exit code.
int Run(const std::vector<saa::cli::Command>& commands, const std::vector<std::string>& plugins) {
  using namespace saa;
  try {
    for (const std::string& p : plugins) avoiders::LoadPlugin(p);
    for (const cli::Command& c : commands) {
      if (!*c.app) continue;
      if (cli::LaunchedByMpi() && !c.mpi) {
        throw engine::InputError(
            "only saa campaign, saa sweep and saa estimate run under mpirun (every rank would run this command alone)");
      }
      return c.run();
    }
  } catch (const engine::ConfigError& e) {
    std::fprintf(stderr, "saa: config error: %s\n", e.what());
    return cli::kExitBadInput;
  } catch (const engine::InputError& e) {
    std::fprintf(stderr, "saa: error: %s\n", e.what());
    return cli::kExitBadInput;
  } catch (const std::invalid_argument& e) {  // a choice the library does not know (a method)
    std::fprintf(stderr, "saa: error: %s\n", e.what());
    return cli::kExitBadInput;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "saa: error: %s\n", e.what());
    return cli::kExitFailure;
  }
  return cli::kExitBadInput;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace saa;
  // A closed pipe on stdout or a FIFO is a write error (EPIPE) reported like any other.
  std::signal(SIGPIPE, SIG_IGN);
  cli::InstallQuitHandlers();
  const std::vector<std::string> args(argv, argv + argc);
  CLI::App app{"saa " + runner::ToolVersion() +
               ": how safe is a sense-and-avoid system? Simulates a piloted quadrotor's encounters."};
  app.require_subcommand(1);
  std::string version = runner::VersionText();
  version.pop_back();  // CLI11 adds the newline
  app.set_version_flag("--version", version);
  std::vector<cli::Command> commands = {cli::AddReplay(app),   cli::AddReport(app),         cli::AddValidate(app),
                                        cli::AddDefaults(app), cli::AddCampaign(app, args), cli::AddSweep(app, args),
                                        cli::AddMerge(app),    cli::AddSample(app),         cli::AddEstimate(app, args),
                                        cli::AddFalsify(app),  cli::AddCheckAvoider(app),   cli::AddGate(app),
                                        cli::AddCompare(app)};
  commands.push_back(cli::AddCommands(app, commands));  // reads the list when it runs
  // Avoider plugins: loaded after parsing, before anything else runs.
  std::vector<std::string> plugins;
  for (const cli::Command& c : commands) {
    if (!c.plugins) continue;
    c.app->add_option("--plugin", plugins, "Load avoiders from this plugin (LIB.so; repeatable)")
        ->take_all()
        ->allow_extra_args(false);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : cli::kExitBadInput;
  }
  return Run(commands, plugins);
}
