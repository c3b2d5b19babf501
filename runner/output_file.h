#pragma once

// Every file saa writes goes through OutputFile: reports, records, traces, summaries.

#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace saa::runner {

/// A write that failed: what() is "FILE: reason" (e.g. "report.json: write failed: No space
/// left on device"). The CLI maps it to exit code 1.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One output file, written in pieces and then committed.
///
/// - A regular file, or a path that does not exist yet, is written atomically: the content
///   goes to a temporary file beside the target, which is flushed to disk and renamed over it
///   at Commit(). Until then the old file is untouched; an error or a destructor without
///   Commit() removes the temporary file, so no partial file is ever left behind.
///   An existing file keeps its permission bits.
/// - A symbolic link is followed (to its final target, which may not exist yet): the link
///   stays a link, and the file it points to receives the content.
/// - An existing target that is not a regular file (a character device such as /dev/null, a
///   FIFO) is never replaced: it is opened at the first write and written directly.
///   A directory or a socket is an error.
/// Every write, flush and close is checked; a failure throws OutputError.
/// Not thread-safe: one thread writes one file.
class OutputFile {
 public:
  /// Resolves `path` and, for an atomic write, creates the temporary file now, so that an
  /// unwritable destination fails before any work. Throws OutputError.
  explicit OutputFile(std::string path);
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  /// Appends `data` (buffered). Throws OutputError.
  void Write(std::string_view data);
  /// Flushes, syncs and (atomic writes) renames the temporary file over the target.
  /// Throws OutputError; nothing may be written after it.
  void Commit();

  /// The path as given.
  const std::string& path() const { return path_; }
  /// True when the target is written in place (device, FIFO), false when renamed into place.
  bool direct() const { return direct_; }

 private:
  void Flush();
  [[noreturn]] void Fail(const std::string& what, int error);

  std::string path_;    // as given, for messages
  std::string target_;  // after following symbolic links
  std::string tmp_;     // atomic writes: the temporary file
  int slot_ = -1;       // its entry in the signal-time clean-up table
  int fd_ = -1;
  bool direct_ = false;
  bool committed_ = false;
  std::string buffer_;
};

/// Writes `content` to `path` as one OutputFile.
void WriteOutputFile(const std::string& path, std::string_view content);

/// Writes all of `data` to the open descriptor `fd`, retrying short writes and EINTR.
/// Throws OutputError "NAME: write failed: reason" (e.g. NAME = "stdout").
void WriteAll(int fd, std::string_view data, const std::string& name);

/// Removes every temporary file of an OutputFile not yet committed. Async-signal-safe: for a
/// signal handler that is about to _exit().
void RemoveTemporaryFilesFromSignalHandler() noexcept;

/// Two outputs naming one file would overwrite each other (a report renamed over its journal
/// loses the journal): refused before any work. Devices and FIFOs may take several.
void CheckDistinctOutputs(const std::vector<std::pair<std::string, std::string>>& outputs);

}  // namespace saa::runner
