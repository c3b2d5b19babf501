#include "pages/export.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>

#include "runner/output_file.h"

extern char** environ;

namespace saa::pages {
namespace {

bool Executable(const std::string& path) { return !path.empty() && ::access(path.c_str(), X_OK) == 0; }

std::string Base64Decode(const std::string& in) {
  if (in.size() % 4 != 0) throw std::runtime_error("the browser's export is not base64");
  std::string out(in.size() / 4 * 3, '\0');
  const int n = EVP_DecodeBlock(reinterpret_cast<unsigned char*>(out.data()), reinterpret_cast<const unsigned char*>(in.data()),
                                static_cast<int>(in.size()));
  if (n < 0) throw std::runtime_error("the browser's export is not base64");
  std::size_t size = static_cast<std::size_t>(n);
  for (std::size_t i = in.size(); i > 0 && in[i - 1] == '='; --i) --size;  // EVP_DecodeBlock counts padding
  out.resize(size);
  return out;
}

// A temporary directory, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    const char* base = std::getenv("TMPDIR");
    std::string pattern = std::string(base && *base ? base : "/tmp") + "/saa-figures.XXXXXX";
    if (!::mkdtemp(pattern.data())) throw std::runtime_error("cannot create a temporary directory in " + pattern);
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    // Chromium keeps its singleton socket in a directory of its own in $TMPDIR
    // (org.chromium.Chromium.XXXXXX), which a browser that was ended cannot remove; the
    // profile's SingletonSocket link names it. (Pointing the browser's TMPDIR inside this
    // directory instead makes the socket's path too long for a Unix socket under a deep $TMPDIR.)
    const std::filesystem::path socket = std::filesystem::read_symlink(path_ + "/profile/SingletonSocket", ignored);
    if (!ignored && socket.parent_path().filename().string().rfind("org.chromium.Chromium.", 0) == 0) {
      std::filesystem::remove_all(socket.parent_path(), ignored);
    }
    std::filesystem::remove_all(path_, ignored);
  }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

std::string FindChromium() {
  if (const char* env = std::getenv("SAA_CHROMIUM"); env && *env) {
    if (!Executable(env)) throw std::runtime_error(std::string("SAA_CHROMIUM=") + env + ": not an executable");
    return env;
  }
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    for (const char* name : {"chromium", "chromium-browser"}) {
      const std::string candidate = (dir.empty() ? "." : dir) + "/" + name;
      if (Executable(candidate)) return candidate;
    }
  }
  throw std::runtime_error(
      "static figures are drawn in headless Chromium, and there is none: install Debian's chromium "
      "(apt-get install chromium) or set SAA_CHROMIUM to a Chromium or Chrome executable");
}

std::vector<std::string> ExportFigures(const Page& page, const std::string& dir, const ExportOptions& options) {
  struct stat st {};
  if (::stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode)) throw std::runtime_error(dir + ": not a directory");
  const std::string browser = FindChromium();
  TempDir tmp;
  const std::string html = tmp.path() + "/page.html", dom = tmp.path() + "/dom.html", log = tmp.path() + "/chromium.log";
  {
    std::ofstream out(html, std::ios::binary);
    out << page.Html(true, options.png_scale);  // for export: without the interactive layers
    if (!out.flush()) throw std::runtime_error(html + ": cannot write the page to draw");
  }
  // Flags as for any headless run on a closed network: no background connections, a fresh profile.
  std::vector<std::string> args = {browser, "--headless", "--disable-gpu", "--disable-quic", "--no-first-run",
                                   "--disable-background-networking", "--disable-component-update", "--disable-sync",
                                   "--hide-scrollbars", "--user-data-dir=" + tmp.path() + "/profile",
                                   "--virtual-time-budget=600000", "--dump-dom", "file://" + html};
  if (::geteuid() == 0) args.insert(args.begin() + 1, "--no-sandbox");  // Chromium refuses root otherwise
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, dom.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  // The browser and every process it starts in a process group of their own: a terminal's
  // Ctrl-C reaches saa alone, and saa ends the whole group, so no renderer outlives the
  // profile it writes in.
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attributes, 0);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, browser.c_str(), &actions, &attributes, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (spawned != 0) throw std::runtime_error(browser + ": cannot start it");
  // Ends the browser's group, then reaps the browser: until it is reaped its pid, which names
  // the group, cannot be another process's.
  int status = 0;
  const auto end_browser = [&] {
    ::kill(-pid, SIGKILL);
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(options.timeout_s);
  for (;;) {
    siginfo_t info{};
    const int r = ::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT);
    if (r == 0 && info.si_pid == pid) break;  // it exited; not reaped yet
    if (r < 0 && errno != EINTR) throw std::runtime_error(browser + ": lost track of it");
    if (options.stop && options.stop->load()) {
      end_browser();
      throw ExportInterrupted();
    }
    if (std::chrono::steady_clock::now() > deadline) {
      end_browser();
      throw std::runtime_error(browser + ": drew nothing in " + std::to_string(static_cast<int>(options.timeout_s)) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  end_browser();  // it has exited: this ends what it left behind in its group, and reaps it
  // A stop asked for while the browser ran is a stop, whatever the browser did meanwhile (it may
  // have ended between two looks at the flag, or failed under the same signal's load).
  if (options.stop && options.stop->load()) throw ExportInterrupted();
  const std::string text = Slurp(dom);
  const std::string key = "data-result=\"";
  const std::size_t at = text.find(key);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || at == std::string::npos) {
    std::string tail = Slurp(log);
    if (tail.size() > 2000) tail = "…" + tail.substr(tail.size() - 2000);
    throw std::runtime_error(browser + ": the figures did not draw (exit " +
                             std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) + "); its log ends:\n" + tail);
  }
  const std::size_t end = text.find('"', at + key.size());
  const nlohmann::json result = nlohmann::json::parse(Base64Decode(text.substr(at + key.size(), end - at - key.size())));
  if (!result["errors"].empty()) throw std::runtime_error("a figure did not draw: " + result["errors"].dump());
  std::vector<std::string> written;
  for (const nlohmann::json& f : result["figures"]) {
    const std::string id = f["id"];
    for (const std::string& format : options.formats) {
      const std::string path = dir + "/" + id + "." + format;
      if (format == "svg") {
        runner::WriteOutputFile(path, f["svg"].get<std::string>());
      } else if (format == "png") {
        const std::string url = f["png"];
        const std::string prefix = "data:image/png;base64,";
        if (url.rfind(prefix, 0) != 0) throw std::runtime_error(id + ": the browser gave no PNG");
        runner::WriteOutputFile(path, Base64Decode(url.substr(prefix.size())));
      } else {
        throw std::runtime_error("unknown figure format " + format + " (png or svg)");
      }
      written.push_back(path);
    }
  }
  return written;
}

}  // namespace saa::pages
