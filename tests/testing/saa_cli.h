#pragma once

// Running the saa binary from tests: exit code and output, with stdout and stderr apart where
// a test needs them apart.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "testing/files.h"

namespace saa::testing {

struct Result {
  int exit_code = -1;
  std::string output;  // stdout and stderr together
};

inline std::string WriteTemp(const std::string& name, const std::string& content) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << content;
  return path;
}

/// Runs a shell command line as it is, collecting its stdout.
inline Result Shell(const std::string& cmd) {
  Result r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  char buf[4096];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, pipe)) r.output.append(buf, n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// Runs `saa ARGS` through the shell, stdout and stderr together.
inline Result Saa(const std::string& args) { return Shell(std::string(SAA_BINARY) + " " + args + " 2>&1"); }

/// A saa process running in the background, its stdout and stderr going to files.
class Background {
 public:
  /// `stdout_fd` >= 0: the child's stdout (for pipes); otherwise a file beside stderr's.
  Background(const std::vector<std::string>& args, const std::string& name, int stdout_fd = -1)
      : out_(::testing::TempDir() + "/" + name + ".stdout"), err_(::testing::TempDir() + "/" + name + ".stderr") {
    pid_ = fork();
    if (pid_ == 0) {
      const int out = stdout_fd >= 0 ? stdout_fd : ::open(out_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int err = ::open(err_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      ::dup2(out, STDOUT_FILENO);
      ::dup2(err, STDERR_FILENO);
      std::vector<char*> argv{const_cast<char*>(SAA_BINARY)};
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(SAA_BINARY, argv.data());
      _exit(127);
    }
  }
  ~Background() {
    if (pid_ > 0 && !waited_) {
      ::kill(pid_, SIGKILL);
      Wait();
    }
  }
  pid_t pid() const { return pid_; }
  void Signal(int sig) const { ::kill(pid_, sig); }
  /// Waits for the process; its exit code, or -signal when a signal ended it.
  int Wait() {
    int status = 0;
    ::waitpid(pid_, &status, 0);
    waited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : WIFSIGNALED(status) ? -WTERMSIG(status) : -1000;
  }
  std::string out() const { return Slurp(out_); }
  std::string err() const { return Slurp(err_); }

 private:
  std::string out_, err_;
  pid_t pid_ = -1;
  bool waited_ = false;
};

/// Lines in a file now.
inline int LineCount(const std::string& path) {
  std::istringstream lines(Slurp(path));
  int n = 0;
  for (std::string line; std::getline(lines, line);) ++n;
  return n;
}

/// Polls until `path` holds at least `lines` lines, for up to a minute (sanitizer builds are slow).
inline bool WaitForLines(const std::string& path, int lines) {
  for (int i = 0; i < 12000; ++i) {
    if (LineCount(path) >= lines) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

}  // namespace saa::testing
