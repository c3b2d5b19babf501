#include "runner/output_file.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "testing/files.h"

namespace saa::runner {
namespace {

namespace fs = std::filesystem;

using saa::testing::Entries;
using saa::testing::Slurp;

std::string Dir(const std::string& name) { return saa::testing::FreshDir("output_" + name); }

TEST(OutputFile, RegularFileIsReplacedAtomicallyKeepingItsPermissions) {
  const std::string dir = Dir("regular"), path = dir + "/report.json";
  WriteOutputFile(path, "first");
  ::chmod(path.c_str(), 0640);
  {
    OutputFile f(path);
    f.Write("sec");
    f.Write("ond");
    EXPECT_EQ(Slurp(path), "first") << "the old file must stay until Commit";
    EXPECT_EQ(Entries(dir), 2) << "the temporary file lives beside the target";
    f.Commit();
  }
  EXPECT_EQ(Slurp(path), "second");
  EXPECT_EQ(Entries(dir), 1);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
}

TEST(OutputFile, AbandonedOrFailedWritesLeaveTheOldFileAndNoTemporary) {
  const std::string dir = Dir("abandoned"), path = dir + "/report.json";
  WriteOutputFile(path, "old");
  {
    OutputFile f(path);
    f.Write("half a report");
  }  // no Commit: an exception unwound past it
  EXPECT_EQ(Slurp(path), "old");
  EXPECT_EQ(Entries(dir), 1);
  EXPECT_THROW(WriteOutputFile(dir + "/missing/report.json", "x"), OutputError);
  try {
    OutputFile f(dir);
    FAIL() << "opened a directory";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()), dir + ": is a directory; give a file name");
  }
}

TEST(OutputFile, AWriteBeyondTheFileSizeLimitFailsAndLeavesNothingBehind) {
  // A real failing write(2) on a regular file: a child with RLIMIT_FSIZE of 4 KiB (SIGXFSZ
  // ignored, so the write returns EFBIG) writes 64 KiB.
  const std::string dir = Dir("efbig"), path = dir + "/report.json";
  WriteOutputFile(path, "old");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::signal(SIGXFSZ, SIG_IGN);
    const rlimit lim{4096, 4096};
    setrlimit(RLIMIT_FSIZE, &lim);
    try {
      WriteOutputFile(path, std::string(1 << 16, 'x'));
    } catch (const OutputError& e) {
      const std::string expected = path + ": write failed: File too large";
      _exit(std::string(e.what()) == expected ? 0 : 2);
    }
    _exit(1);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: the write did not fail; 2: wrong message";
  EXPECT_EQ(Slurp(path), "old");
  EXPECT_EQ(Entries(dir), 1) << "the temporary file was left behind";
}

TEST(OutputFile, SymbolicLinksAreFollowedAndStayLinks) {
  const std::string dir = Dir("symlink");
  fs::create_directories(dir + "/real");
  fs::create_symlink("real/report.json", dir + "/link.json");  // dangling until written
  fs::create_symlink("link.json", dir + "/link2.json");        // a chain
  WriteOutputFile(dir + "/link2.json", "through two links");
  EXPECT_TRUE(fs::is_symlink(dir + "/link.json"));
  EXPECT_TRUE(fs::is_symlink(dir + "/link2.json"));
  EXPECT_EQ(Slurp(dir + "/real/report.json"), "through two links");
  EXPECT_EQ(Entries(dir + "/real"), 1);
  fs::create_symlink("loop_b", dir + "/loop_a");
  fs::create_symlink("loop_a", dir + "/loop_b");
  EXPECT_THROW(WriteOutputFile(dir + "/loop_a", "x"), OutputError);
}

TEST(OutputFile, AFifoIsWrittenInPlaceAndNeverReplaced) {
  const std::string dir = Dir("fifo"), path = dir + "/pipe";
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  std::string got;
  std::thread reader([&] { got = Slurp(path); });
  WriteOutputFile(path, std::string(200000, 'r'));  // more than a pipe buffer
  reader.join();
  EXPECT_EQ(got, std::string(200000, 'r'));
  struct stat st {};
  ASSERT_EQ(::lstat(path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_EQ(Entries(dir), 1);
}

TEST(OutputFile, AFifoWhoseReaderLeftIsABrokenPipeError) {
  const std::string dir = Dir("epipe"), path = dir + "/pipe";
  ASSERT_EQ(::mkfifo(path.c_str(), 0600), 0);
  std::signal(SIGPIPE, SIG_IGN);  // as saa's main does
  std::thread reader([&] {
    const int fd = ::open(path.c_str(), O_RDONLY);
    ::close(fd);  // gone before anything is read
  });
  try {
    OutputFile f(path);
    f.Write(std::string(2 << 20, 'x'));  // beyond the buffer: written (and failing) before Commit
    f.Commit();
    FAIL() << "a write to a FIFO without a reader succeeded";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": write failed: Broken pipe");
  }
  reader.join();
  std::signal(SIGPIPE, SIG_DFL);
}

// Character devices made in a temporary directory (needs CAP_MKNOD, as root in CI): never the
// system's own /dev.
bool MakeDevice(const std::string& path, unsigned minor) { return ::mknod(path.c_str(), S_IFCHR | 0666, makedev(1, minor)) == 0; }

TEST(OutputFile, ACharacterDeviceIsWrittenInPlaceAndAFullOneIsAnError) {
  const std::string dir = Dir("device");
  if (!MakeDevice(dir + "/null", 3) || !MakeDevice(dir + "/full", 7)) GTEST_SKIP() << "mknod needs CAP_MKNOD";
  WriteOutputFile(dir + "/null", "discarded");
  try {
    WriteOutputFile(dir + "/full", "no room");
    FAIL() << "a write to a full device succeeded";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()), dir + "/full: write failed: No space left on device");
  }
  for (const char* name : {"/null", "/full"}) {
    struct stat st {};
    ASSERT_EQ(::lstat((dir + name).c_str(), &st), 0);
    EXPECT_TRUE(S_ISCHR(st.st_mode)) << name << " was replaced";
  }
  EXPECT_EQ(Entries(dir), 2);
}

TEST(OutputFile, WriteAllReportsTheDescriptorsError) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::close(fds[0]);
  std::signal(SIGPIPE, SIG_IGN);
  try {
    WriteAll(fds[1], "x", "stdout");
    FAIL() << "wrote to a pipe without a reader";
  } catch (const OutputError& e) {
    EXPECT_EQ(std::string(e.what()), "stdout: write failed: Broken pipe");
  }
  std::signal(SIGPIPE, SIG_DFL);
  ::close(fds[1]);
}

}  // namespace
}  // namespace saa::runner
