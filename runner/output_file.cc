#include "runner/output_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstring>
#include <filesystem>

#include "engine/json_input.h"

namespace saa::runner {
namespace {

constexpr std::size_t kBufferBytes = std::size_t{1} << 20;

// Temporary files alive now, for a signal handler to remove before it exits. Fixed storage,
// no allocation: the handler may run at any moment.
struct TempSlot {
  std::atomic<int> state{0};  // 0 free, 1 being filled in, 2 holds a path
  char path[PATH_MAX] = {};
};
TempSlot g_temp_slots[16];

int ClaimSlot(const std::string& path) {
  if (path.size() >= PATH_MAX) return -1;
  for (int i = 0; i < 16; ++i) {
    int expected = 0;
    if (!g_temp_slots[i].state.compare_exchange_strong(expected, 1)) continue;
    std::memcpy(g_temp_slots[i].path, path.c_str(), path.size() + 1);
    g_temp_slots[i].state.store(2);
    return i;
  }
  return -1;  // more than 16 open at once: still correct, only not cleaned up on a signal
}

void ReleaseSlot(int slot) {
  if (slot >= 0) g_temp_slots[slot].state.store(0);
}

std::string Directory(const std::string& path) {
  const std::size_t slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

// Writes all of `data`, retrying short writes and EINTR; 0, or the errno of the failure.
int WriteFully(int fd, std::string_view data) {
  std::size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::write(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return n < 0 ? errno : EIO;
    done += static_cast<std::size_t>(n);
  }
  return 0;
}

const char* KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  return "not a regular file";
}

}  // namespace

OutputFile::OutputFile(std::string path) : path_(std::move(path)) {
  if (path_.empty()) throw OutputError("output path is empty");
  // Follow symbolic links to the file that will receive the content (it may not exist yet).
  target_ = path_;
  for (int hops = 0;; ++hops) {
    struct stat lst {};
    if (::lstat(target_.c_str(), &lst) != 0 || !S_ISLNK(lst.st_mode)) break;
    if (hops == 40) Fail("too many levels of symbolic links", ELOOP);
    char link[PATH_MAX];
    const ssize_t n = ::readlink(target_.c_str(), link, sizeof link - 1);
    if (n < 0) Fail("cannot read the symbolic link", errno);
    const std::string next(link, static_cast<std::size_t>(n));
    target_ = next.front() == '/' ? next : Directory(target_) + "/" + next;
  }
  struct stat st {};
  const bool exists = ::stat(target_.c_str(), &st) == 0;
  if (!exists && errno != ENOENT) Fail("cannot inspect", errno);
  if (exists && !S_ISREG(st.st_mode)) {
    if (S_ISDIR(st.st_mode) || S_ISSOCK(st.st_mode)) {
      throw OutputError(path_ + ": is " + KindOf(st.st_mode) + "; give a file name");
    }
    // A device or FIFO: written in place, never replaced. Opened at the first write (a FIFO's
    // open waits for its reader); checked for permission now.
    if (::access(target_.c_str(), W_OK) != 0) Fail("cannot write", errno);
    direct_ = true;
    return;
  }
  // A regular file or a new one: a temporary file beside it, created exclusively. The name is
  // registered for the signal handler before the file exists, so that a signal between the two
  // cannot leave it behind (the handler's unlink of a name not yet created is harmless).
  static std::atomic<unsigned> counter{0};
  for (int attempt = 0; fd_ < 0; ++attempt) {
    tmp_ = target_ + ".tmp." + std::to_string(::getpid()) + "." + std::to_string(counter++);
    slot_ = ClaimSlot(tmp_);
    fd_ = ::open(tmp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, exists ? 0600 : 0666);
    if (fd_ >= 0) break;
    const int e = errno;
    ReleaseSlot(slot_);  // the name is someone else's file, or nothing
    slot_ = -1;
    if (e != EEXIST || attempt == 100) {
      tmp_.clear();
      Fail("cannot create a file in " + Directory(target_), e);
    }
  }
  if (exists && ::fchmod(fd_, st.st_mode & 07777) != 0) Fail("cannot set the permissions of the temporary file", errno);
}

OutputFile::~OutputFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_ && !tmp_.empty()) ::unlink(tmp_.c_str());
  ReleaseSlot(slot_);
}

void OutputFile::Fail(const std::string& what, int error) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  if (!tmp_.empty()) ::unlink(tmp_.c_str());
  tmp_.clear();
  ReleaseSlot(slot_);
  slot_ = -1;
  committed_ = true;  // nothing left to clean up
  throw OutputError(path_ + ": " + what + ": " + std::strerror(error));
}

void OutputFile::Write(std::string_view data) {
  if (committed_) throw OutputError(path_ + ": written after it was committed");
  buffer_.append(data);
  if (buffer_.size() >= kBufferBytes) Flush();
}

void OutputFile::Flush() {
  if (buffer_.empty()) return;
  if (fd_ < 0) {  // a direct target, opened at the first write
    fd_ = ::open(target_.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
    if (fd_ < 0) Fail("cannot open", errno);
  }
  if (const int error = WriteFully(fd_, buffer_)) Fail("write failed", error);
  buffer_.clear();
}

void OutputFile::Commit() {
  if (committed_) throw OutputError(path_ + ": committed twice");
  Flush();
  if (direct_ && fd_ < 0) {  // nothing written: still open it, so that a FIFO's reader sees the end
    fd_ = ::open(target_.c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
    if (fd_ < 0) Fail("cannot open", errno);
  }
  if (!direct_ && ::fsync(fd_) != 0) Fail("fsync failed", errno);
  if (fd_ >= 0 && ::close(fd_) != 0) {
    fd_ = -1;
    Fail("close failed", errno);
  }
  fd_ = -1;
  if (!direct_) {
    if (::rename(tmp_.c_str(), target_.c_str()) != 0) Fail("cannot rename the temporary file into place", errno);
    // Make the rename itself durable: sync the directory entry.
    const int dir = ::open(Directory(target_).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dir >= 0) {
      ::fsync(dir);
      ::close(dir);
    }
  }
  committed_ = true;
  ReleaseSlot(slot_);
  slot_ = -1;
}

void WriteOutputFile(const std::string& path, std::string_view content) {
  OutputFile f(path);
  f.Write(content);
  f.Commit();
}

void WriteAll(int fd, std::string_view data, const std::string& name) {
  if (const int error = WriteFully(fd, data)) throw OutputError(name + ": write failed: " + std::strerror(error));
}

void RemoveTemporaryFilesFromSignalHandler() noexcept {
  for (TempSlot& s : g_temp_slots) {
    if (s.state.load() == 2) ::unlink(s.path);
  }
}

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
        throw engine::InputError(outputs[i].first + " and " + outputs[j].first + " name the same file, " + outputs[i].second +
                                 ": give each its own");
      }
    }
  }
}

}  // namespace saa::runner
