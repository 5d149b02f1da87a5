// The one-writer lock: another process is refused and told who holds it; a forked child does
// not hold its parent's lock (job processes and workers are forked); the kernel drops it when
// its holder dies, by kill -9 too.
#include "core/exclusive_lock.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <system_error>

#include <gtest/gtest.h>

namespace quadcrl {
namespace {

namespace fs = std::filesystem;

fs::path lock_file() {
  const fs::path dir = fs::temp_directory_path() / ("exclusive_lock_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / "test.lock";
}

// Runs `body` in a forked child; returns its exit code (a child that throws exits 99).
template <class Body>
int in_a_child(Body body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    try {
      ::_exit(body());
    } catch (...) {
      ::_exit(99);
    }
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 100;
}

// 0: the child took the lock; 1: it was refused naming `holder`; 2: refused naming another.
int child_takes(const fs::path& file, pid_t holder) {
  return in_a_child([&] {
    try {
      ExclusiveLock lock(file, "the test resource", "hint");
      return 0;
    } catch (const ResourceInUse& e) {
      const std::string expected = "the test resource is in use by pid " + std::to_string(holder) + "; hint";
      return e.holder() == holder && e.what() == expected ? 1 : 2;
    }
  });
}

// A child that runs `setup`, tells that it has, and waits to be killed; returns its pid once
// `setup` is done.
template <class Setup>
pid_t waiting_child(Setup setup) {
  int ready[2];
  if (::pipe(ready) != 0) throw std::system_error(errno, std::generic_category(), "pipe");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(ready[0]);
    setup();
    if (::write(ready[1], "x", 1) != 1) ::_exit(3);
    ::pause();
    ::_exit(0);
  }
  ::close(ready[1]);
  char byte = 0;
  const bool is_ready = ::read(ready[0], &byte, 1) == 1;
  ::close(ready[0]);
  if (!is_ready) throw std::runtime_error("the child died before it was ready");
  return pid;
}

void kill_and_reap(pid_t pid) {
  ::kill(pid, SIGKILL);
  ::waitpid(pid, nullptr, 0);
}

TEST(ExclusiveLock, AnotherProcessIsRefusedNamingTheHolder) {
  const fs::path file = lock_file();
  {
    ExclusiveLock lock(file, "the test resource", "hint");
    EXPECT_EQ(child_takes(file, ::getpid()), 1);
  }
  EXPECT_EQ(child_takes(file, ::getpid()), 0) << "the lock outlived its object";
  fs::remove_all(file.parent_path());
}

TEST(ExclusiveLock, AForkedChildDoesNotHoldItsParentsLock) {
  const fs::path file = lock_file();
  std::optional<ExclusiveLock> lock(std::in_place, file, "the test resource", "hint");
  const pid_t child = waiting_child([] {});  // keeps the lock's descriptor open, as a job process would
  lock.reset();
  EXPECT_EQ(child_takes(file, child), 0) << "the forked child held the lock";
  kill_and_reap(child);
  fs::remove_all(file.parent_path());
}

TEST(ExclusiveLock, TheLockGoesWithItsHoldersDeath) {
  const fs::path file = lock_file();
  // Left for the kernel to drop: the child dies by SIGKILL, holding it.
  const pid_t holder = waiting_child([&] { new ExclusiveLock(file, "the test resource", "hint"); });
  EXPECT_EQ(child_takes(file, holder), 1);
  kill_and_reap(holder);
  EXPECT_EQ(child_takes(file, holder), 0) << "the lock outlived its holder";
  fs::remove_all(file.parent_path());
}

TEST(ExclusiveLock, AFileThatCannotBeOpenedIsAClearError) {
  try {
    ExclusiveLock lock("/nonexistent-folder/x.lock", "the test resource", "hint");
    ADD_FAILURE() << "locked a file in a folder that does not exist";
  } catch (const std::system_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-folder/x.lock"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace quadcrl
