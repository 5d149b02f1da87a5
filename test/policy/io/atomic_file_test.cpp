// write_file_atomically: a reader sees the old content or the whole new one, and a write that
// fails half-way leaves the old file and no temporary file behind.
#include "policy/io/atomic_file.hpp"

#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <fstream>
#include <iterator>
#include <string>
#include <system_error>

#include <gtest/gtest.h>

namespace quadcrl::policy {
namespace {

std::string text_of(const std::filesystem::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::filesystem::path fresh_dir() {
  const auto dir = std::filesystem::temp_directory_path() / ("quadcrl_atomic_test_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// Files of this process may grow to `bytes` while it lives (a disk that fills up, exactly:
// write() writes up to the limit, then fails with EFBIG).
class FileSizeLimit {
 public:
  explicit FileSizeLimit(rlim_t bytes) : old_handler_(::signal(SIGXFSZ, SIG_IGN)) {
    ::getrlimit(RLIMIT_FSIZE, &old_);
    const rlimit limit{bytes, old_.rlim_max};
    ::setrlimit(RLIMIT_FSIZE, &limit);
  }
  ~FileSizeLimit() {
    ::setrlimit(RLIMIT_FSIZE, &old_);
    ::signal(SIGXFSZ, old_handler_);
  }

 private:
  rlimit old_{};
  sighandler_t old_handler_;
};

TEST(AtomicFile, ReplacesTheWholeContent) {
  const auto dir = fresh_dir();
  write_file_atomically(dir / "f.txt", "first");
  write_file_atomically(dir / "f.txt", "second");
  EXPECT_EQ(text_of(dir / "f.txt"), "second");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1);
  std::filesystem::remove_all(dir);
}

TEST(AtomicFile, FailureLeavesThePreviousFileIntact) {
  const auto dir = fresh_dir();
  write_file_atomically(dir / "f.txt", "first version");
  try {
    const FileSizeLimit limit(4);  // the new content is torn after 4 bytes
    write_file_atomically(dir / "f.txt", "second version, longer");
    ADD_FAILURE() << "the write did not fail";
  } catch (const std::system_error& e) {
    EXPECT_EQ(e.code().value(), EFBIG);
    EXPECT_NE(std::string(e.what()).find("write " + (dir / "f.txt").string()), std::string::npos) << e.what();
  }
  EXPECT_EQ(text_of(dir / "f.txt"), "first version");
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1) << "a temporary file was left behind";
  std::filesystem::remove_all(dir);
}

TEST(AtomicFile, AMissingFolderIsNamed) {
  const auto dir = fresh_dir();
  try {
    write_file_atomically(dir / "missing" / "f.txt", "x");
    ADD_FAILURE() << "the write did not fail";
  } catch (const std::system_error& e) {
    EXPECT_EQ(e.code().value(), ENOENT);
    EXPECT_NE(std::string(e.what()).find((dir / "missing").string()), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// The pid of a process that has exited (and been reaped).
pid_t dead_pid() {
  const pid_t pid = ::fork();
  if (pid == 0) ::_exit(0);
  ::waitpid(pid, nullptr, 0);
  return pid;
}

TEST(AtomicFile, OnlyTheTemporariesOfDeadWritersAreRemoved) {
  const auto dir = fresh_dir();
  const auto target = dir / "memory.soim";
  const auto dead = dir / ("memory.soim.tmp." + std::to_string(dead_pid()));
  const auto live = temporary_sibling(target);                                     // this process's: a write in progress
  const auto other = dir / ("checkpoint.qcrl.tmp." + std::to_string(dead_pid()));  // another file's
  for (const auto& p : {target, dead, live, other}) std::ofstream(p) << "x";
  EXPECT_EQ(remove_abandoned_temporaries(target), 1);
  EXPECT_FALSE(std::filesystem::exists(dead));
  EXPECT_TRUE(std::filesystem::exists(live));
  EXPECT_TRUE(std::filesystem::exists(other));
  EXPECT_TRUE(std::filesystem::exists(target));
  std::filesystem::remove_all(dir);
}

// A suffix no pid can be (past int, or not a number) names no writer of ours: it is left
// alone, and the files after it are still looked at.
TEST(AtomicFile, ATemporaryNamedByNoPidIsLeftAlone) {
  const auto dir = fresh_dir();
  const auto target = dir / "memory.soim";
  const auto huge = dir / "memory.soim.tmp.99999999999", word = dir / "memory.soim.tmp.x1", zero = dir / "memory.soim.tmp.0";
  const auto dead = dir / ("memory.soim.tmp." + std::to_string(dead_pid()));
  for (const auto& p : {huge, word, zero, dead}) std::ofstream(p) << "x";
  EXPECT_EQ(remove_abandoned_temporaries(target), 1);
  EXPECT_FALSE(std::filesystem::exists(dead));
  for (const auto& p : {huge, word, zero}) EXPECT_TRUE(std::filesystem::exists(p)) << p;
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace quadcrl::policy
