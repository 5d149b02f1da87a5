// The crash points themselves: a process dies by SIGKILL on exactly the pass it was told,
// at the point it was told, once across processes when asked; a typo arms nothing. Each case
// runs in a forked child, because the variable is read once per process.
#include "faults/crash_point.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "test/allocation_counter.hpp"

namespace quadcrl::faults {
namespace {

// Runs `body` in a child with QUADCRL_CRASH_AT=at; returns its wait status.
int run_child(const std::string& at, const std::string& once_file, const std::function<void()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setenv("QUADCRL_CRASH_AT", at.c_str(), 1);
    if (!once_file.empty()) ::setenv("QUADCRL_CRASH_ONCE", once_file.c_str(), 1);
    body();
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

bool killed(int status) { return WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL; }

// Passes `point` `times` times, writing the count reached to the pipe before each pass.
std::function<void()> passes(CrashPoint point, int times, int report_fd) {
  return [=] {
    for (int i = 1; i <= times; ++i) {
      const char count = static_cast<char>(i);
      (void)!::write(report_fd, &count, 1);
      crash_point(point);
    }
  };
}

int last_count(int read_fd) {
  char c = 0, last = 0;
  while (::read(read_fd, &c, 1) == 1) last = c;
  return last;
}

TEST(CrashPoint, DiesOnTheNthPassAndNotBefore) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const int status = run_child("checkpoint-write:3", "", passes(CrashPoint::kCheckpointWrite, 5, fds[1]));
  ::close(fds[1]);
  EXPECT_TRUE(killed(status));
  EXPECT_EQ(last_count(fds[0]), 3);
  ::close(fds[0]);
}

TEST(CrashPoint, OtherPointsAndAnUnarmedProcessGoOn) {
  EXPECT_EQ(run_child("sync-publish", "", [] { crash_point(CrashPoint::kCheckpointWrite); }), 0);
  EXPECT_EQ(run_child("", "", [] { crash_point(CrashPoint::kSyncPublish); }), 0);
}

TEST(CrashPoint, AMalformedVariableArmsNothing) {
  for (const char* at : {"sync-publsh", "sync-publish:0", "sync-publish:x", "sync-publish:2x"}) {
    EXPECT_EQ(run_child(at, "", [] { crash_point(CrashPoint::kSyncPublish); }), 0) << at;
  }
}

// The milliseconds `body` took in a child with QUADCRL_STALL_AT=stall_at (its exit code:
// tenths of a second, so the parent need not time the fork).
int stalled_tenths(const std::string& stall_at, const std::function<void()>& body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setenv("QUADCRL_STALL_AT", stall_at.c_str(), 1);
    const auto start = std::chrono::steady_clock::now();
    body();
    ::_exit(static_cast<int>(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() * 10));
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(StallPoint, EveryPassThroughAListedPointSleepsItsTime) {
  const auto body = [] {
    crash_point(CrashPoint::kJobTableSave);
    crash_point(CrashPoint::kJobTableSave);
    crash_point(CrashPoint::kSubmitCheck);
    crash_point(CrashPoint::kSyncPublish);
  };
  EXPECT_EQ(stalled_tenths("job-table-save:200,submit-check:300", body), 7);
  EXPECT_EQ(stalled_tenths("memory-save:500", body), 0);
  EXPECT_EQ(stalled_tenths("", body), 0);
}

TEST(StallPoint, AMalformedListStallsNothing) {
  const auto body = [] { crash_point(CrashPoint::kJobTableSave); };
  for (const char* at : {"job-table-save", "job-table-save:x", "job-table-sav:300", "job-table-save:300,", "job-table-save:-1",
                         "job-table-save:300,nope:1"})
    EXPECT_EQ(stalled_tenths(at, body), 0) << at;
}

TEST(CrashPoint, OnceFileLetsOnlyTheFirstProcessDie) {
  const std::filesystem::path once = std::filesystem::temp_directory_path() / ("crash-once-" + std::to_string(::getpid()));
  std::filesystem::remove(once);
  const auto body = [] { crash_point(CrashPoint::kParameterAdd); };
  EXPECT_TRUE(killed(run_child("parameter-add", once, body)));
  EXPECT_TRUE(std::filesystem::exists(once));
  EXPECT_EQ(run_child("parameter-add", once, body), 0);
  std::filesystem::remove(once);
}

void nothing() {}

// Registers exit handlers until glibc's current block of them is full, so the next
// registration would allocate. Measures the block: the registrations between two that
// allocate (a block's first entry is taken by the registration that allocated it).
void fill_exit_handler_block() {
  const auto allocating_registration = [] {
    for (int i = 0; i < 1000; ++i) {
      if (quadcrl::testing::allocations_during([] { std::atexit(nothing); }) > 0) return;
    }
    std::_Exit(100);  // no registration allocated: nothing is measured
  };
  allocating_registration();
  int block = 1;
  while (quadcrl::testing::allocations_during([] { std::atexit(nothing); }) == 0) ++block;
  for (int i = 1; i < block; ++i) std::atexit(nothing);
}

// The first pass may run under the statistics' cross-process mutex, where nothing may
// allocate: reading the environment must not register a destructor when the handlers'
// block is full.
TEST(CrashPoint, TheFirstPassAllocatesNothingEvenWhenTheExitHandlersAreFull) {
  const int status = run_child("", "", [] {
    fill_exit_handler_block();
    ::_exit(static_cast<int>(quadcrl::testing::allocations_during([] { crash_point(CrashPoint::kStatisticsLock); })));
  });
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "allocations (100: no exit-handler registration allocated)";
}

TEST(CrashPoint, EveryPointHasAUniqueNameThatMapsBack) {
  for (const CrashPointName& entry : kCrashPoints) {
    EXPECT_EQ(crash_point_name(entry.point), entry.name);
    ASSERT_TRUE(crash_point_named(entry.name));
    EXPECT_EQ(*crash_point_named(entry.name), entry.point);
  }
  EXPECT_FALSE(crash_point_named("nowhere"));
}

}  // namespace
}  // namespace quadcrl::faults
