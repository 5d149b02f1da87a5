// The shared-memory store across real processes: permissions, attach checks, stale
// segments of crashed creators, cleanup, lossless and HOGWILD accumulation, the metrics ring,
// and processes that die holding the statistics lock or half-way through a metrics record.
#include "shm/parameter_store.hpp"

#include <sched.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "test/shm/fresh_process.hpp"

namespace quadcrl::shm {
namespace {

std::string unique_id(const std::string& what) { return "test-" + what + "-" + std::to_string(::getpid()); }

bool segment_exists(const std::string& id) {
  struct stat st {};
  return ::stat(("/dev/shm/quadcrl." + id).c_str(), &st) == 0;
}

// Runs `body` in `n` forked children; returns how many exited with status 0.
template <class Body>
int in_children(int n, Body body) {
  std::vector<pid_t> pids;
  for (int k = 0; k < n; ++k) {
    const pid_t pid = ::fork();
    if (pid == 0) {
      int code = 1;
      try {
        body(k);
        code = 0;
      } catch (...) {
      }
      ::_exit(code);
    }
    pids.push_back(pid);
  }
  int ok = 0;
  for (pid_t pid : pids) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    ok += WIFEXITED(status) && WEXITSTATUS(status) == 0;
  }
  return ok;
}

// Runs `body` in one forked child and returns its wait status.
template <class Body>
int child_status(Body body) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    body();
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

bool killed_by(int status, int signal) { return WIFSIGNALED(status) && WTERMSIG(status) == signal; }
bool exited_cleanly(int status) { return WIFEXITED(status) && WEXITSTATUS(status) == 0; }

const StoreLayout kLayout{1000, 300, 4, 64, 3};

TEST(ParameterStore, CreatedOwnerOnlyAndRemovedByItsOwner) {
  const std::string id = unique_id("perm");
  {
    ParameterStore store = ParameterStore::create(id, kLayout);
    struct stat st {};
    ASSERT_EQ(::stat(("/dev/shm/quadcrl." + id).c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
    EXPECT_TRUE(store.owner());
  }
  EXPECT_FALSE(segment_exists(id));
}

TEST(ParameterStore, AttachersShareThetaAndRefuseAnotherLayout) {
  const std::string id = unique_id("attach");
  ParameterStore store = ParameterStore::create(id, kLayout);
  std::vector<float> theta(1000);
  for (int i = 0; i < 1000; ++i) theta[i] = 0.5f * i;
  store.write_theta(theta);
  EXPECT_EQ(in_children(1,
                        [&](int) {
                          ParameterStore child = ParameterStore::attach(id, kLayout);
                          std::vector<float> seen(1000);
                          child.read_theta(seen);
                          if (seen != theta) throw 1;
                          child.env_steps().fetch_add(7);
                        }),
            1);
  EXPECT_EQ(store.env_steps().load(), 7);
  StoreLayout other = kLayout;
  other.theta_count = 999;
  try {
    ParameterStore::attach(id, other);
    FAIL() << "attached with the wrong θ size";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("sizes differ"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ParameterStore::attach(unique_id("missing"), kLayout), std::system_error);
  EXPECT_THROW(ParameterStore::create("../etc", kLayout), std::invalid_argument);
}

TEST(ParameterStore, LiveSegmentIsRefusedAndACrashedCreatorsIsReplaced) {
  const std::string id = unique_id("stale");
  {
    ParameterStore live = ParameterStore::create(id, kLayout);
    EXPECT_THROW(ParameterStore::create(id, kLayout), std::runtime_error);
  }
  // A creator killed with SIGKILL leaves its segment behind.
  const pid_t pid = ::fork();
  if (pid == 0) {
    ParameterStore crashed = ParameterStore::create(id, kLayout);
    ::kill(::getpid(), SIGKILL);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  ASSERT_TRUE(segment_exists(id));
  ParameterStore fresh = ParameterStore::create(id, kLayout);
  EXPECT_EQ(fresh.env_steps().load(), 0);
}

TEST(ParameterStore, LosslessAddsSumExactlyAndHogwildStaysClose) {
  const std::string id = unique_id("add");
  ParameterStore store = ParameterStore::create(id, kLayout);
  const int workers = 4, rounds = 200;
  for (Accumulate mode : {Accumulate::kLossless, Accumulate::kHogwild}) {
    store.write_theta(std::vector<float>(1000, 0.0f));
    // Each worker adds 0.25 per round: every partial sum is exact in float.
    EXPECT_EQ(in_children(workers,
                          [&](int) {
                            ParameterStore child = ParameterStore::attach(id, kLayout);
                            const std::vector<float> delta(1000, 0.25f);
                            for (int r = 0; r < rounds; ++r) child.add_theta(delta, mode);
                          }),
              workers);
    std::vector<float> theta(1000);
    store.read_theta(theta);
    const float exact = 0.25f * workers * rounds;
    for (float v : theta) {
      ASSERT_TRUE(std::isfinite(v));
      if (mode == Accumulate::kLossless)
        ASSERT_EQ(v, exact);
      else
        ASSERT_LE(v, exact);
    }
    if (mode == Accumulate::kHogwild) {
      double mean = 0;
      for (float v : theta) mean += v / 1000.0;
      EXPECT_GT(mean, 0.25 * exact) << "HOGWILD lost most updates";
    }
  }
}

TEST(ParameterStore, MetricsRingDeliversInOrderAndCountsOverflow) {
  const std::string id = unique_id("ring");
  ParameterStore store = ParameterStore::create(id, kLayout);
  EXPECT_EQ(in_children(2,
                        [&](int w) {
                          ParameterStore child = ParameterStore::attach(id, kLayout);
                          for (int k = 0; k < 20; ++k) child.publish({w, k, k, static_cast<double>(k)});
                        }),
            2);
  MetricsRecord r;
  std::int64_t dropped = 0;
  int seen[2] = {0, 0};
  while (store.drain_one(r, dropped)) {
    ASSERT_EQ(r.env_steps, seen[r.worker]) << "out of order for worker " << r.worker;
    ++seen[r.worker];
  }
  EXPECT_EQ(seen[0] + seen[1], 40);
  EXPECT_EQ(dropped, 0);
  for (int k = 0; k < 200; ++k) store.publish({0, k});  // the ring holds 64
  int drained = 0;
  while (store.drain_one(r, dropped)) ++drained;
  EXPECT_EQ(drained, 64);
  EXPECT_EQ(dropped, 136);
  EXPECT_EQ(r.env_steps, 199);
}

// Four processes merge into the statistics at once: they start together (a counter in the
// segment is their barrier) and each merge is a read, a yield of the core, then a write — a
// window in which, unlocked, another process's merge lands and is lost.
TEST(ParameterStore, SharedStatisticsMergeUnderTheLock) {
  const std::string id = unique_id("stats");
  ParameterStore store = ParameterStore::create(id, kLayout);
  constexpr int kChildren = 4, kMerges = 500;
  EXPECT_EQ(in_children(kChildren,
                        [&](int) {
                          ParameterStore child = ParameterStore::attach(id, kLayout);
                          child.env_steps().fetch_add(1);
                          while (child.env_steps().load() < kChildren) std::this_thread::yield();
                          for (int k = 0; k < kMerges; ++k)
                            child.with_statistics([](double& count, std::span<double> mean, std::span<double>) {
                              const double seen = count, seen_mean = mean[2];
                              std::this_thread::yield();
                              count = seen + 1.0;
                              mean[2] = seen_mean + 2.0;
                            });
                        }),
            kChildren);
  store.with_statistics([](double& count, std::span<double> mean, std::span<double> m2) {
    EXPECT_EQ(count, kChildren * kMerges);
    EXPECT_EQ(mean[2], 2.0 * kChildren * kMerges);
    EXPECT_EQ(m2.size(), 3u);
  });
}

// The ring's reader copies an entry while a writer may be overwriting it (a later lap): the
// copy must be whole or discarded, never a mix. Writer and reader are threads of one mapping,
// so that ThreadSanitizer sees both sides of every access; the writer keeps at most a lap
// and a half ahead (paced by a relaxed counter, which orders nothing), so that it overwrites
// entries while the reader copies them.
TEST(ParameterStore, MetricsRecordsCrossThreadsWholeWhileTheRingLaps) {
  const std::string id = unique_id("lap");
  ParameterStore store = ParameterStore::create(id, {1, 0, 1, 2});  // a ring of 2: it laps all the time
  constexpr int kRecords = 2000;
  std::atomic<std::int64_t> reader_at{0};
  std::jthread writer([&] {  // joined on the way out, also of a failed assertion
    for (int k = 1; k <= kRecords; ++k) {
      while (k - reader_at.load(std::memory_order_relaxed) > 3) std::this_thread::yield();
      store.publish({0, 10 * k, k, static_cast<double>(k)});
    }
  });
  MetricsRecord r;
  std::int64_t dropped = 0, last = 0;
  int drained = 0;
  while (last < kRecords) {
    if (!store.drain_one(r, dropped)) continue;
    ASSERT_GT(r.updates, last) << "out of order";
    ASSERT_EQ(r.env_steps, 10 * r.updates) << "a torn record";
    ASSERT_EQ(r.mean_return, static_cast<double>(r.updates)) << "a torn record";
    last = r.updates;
    reader_at.store(last, std::memory_order_relaxed);
    ++drained;
  }
  writer.join();
  EXPECT_EQ(drained + dropped, kRecords);
}

// A worker killed while it holds the statistics lock (the heartbeat kill can land there):
// another worker and the runner still get the lock, and the dead one's half-done merge is
// not in the statistics. An alarm turns a lock that stays taken into a failure, not a hang.
std::string a_dead_statistics_holder_blocks_no_one() {
  quadcrl::testing::Failures failures;
  const std::string id = unique_id("robust");
  ParameterStore store = ParameterStore::create(id, kLayout);
  const int holder = child_status([&] {
    ::setenv("QUADCRL_CRASH_AT", "statistics-lock", 1);
    ParameterStore child = ParameterStore::attach(id, kLayout);
    child.with_statistics([](double& count, std::span<double> mean, std::span<double>) {
      count += 1.0;
      mean[0] = 99.0;
    });
  });
  failures.expect(killed_by(holder, SIGKILL), "the holder did not die inside the statistics lock");
  const int other = child_status([&] {
    ::alarm(5);
    ParameterStore child = ParameterStore::attach(id, kLayout);
    child.with_statistics([](double& count, std::span<double> mean, std::span<double>) {
      count += 1.0;
      mean[1] = 7.0;
    });
  });
  failures.expect(exited_cleanly(other), "another worker could not take the statistics lock its dead holder left (" +
                                             std::string(killed_by(other, SIGALRM) ? "still waiting after 5 s" : "it failed") +
                                             ")");
  if (!exited_cleanly(other)) return failures.text();
  store.with_statistics([&](double& count, std::span<double> mean, std::span<double>) {
    failures.expect(count == 1.0, "count " + std::to_string(count) + ", expected 1 (the survivor's merge only)");
    failures.expect(mean[0] == 0.0, "the dead holder's half-done merge is in the statistics");
    failures.expect(mean[1] == 7.0, "the survivor's merge is missing");
  });
  return failures.text();
}

TEST(ParameterStore, AHolderKilledInsideTheStatisticsLockBlocksNoOne) {
  quadcrl::testing::expect_in_fresh_process(a_dead_statistics_holder_blocks_no_one);
}

// A worker killed half-way through writing a metrics record: the drain never returns the
// torn record (it counts it as dropped once its writer is gone) and later records still come.
std::string a_torn_metrics_record_is_skipped() {
  quadcrl::testing::Failures failures;
  const std::string id = unique_id("torn");
  ParameterStore store = ParameterStore::create(id, kLayout);
  const int writer = child_status([&] {
    ::setenv("QUADCRL_CRASH_AT", "metrics-ring-write", 1);
    ParameterStore::attach(id, kLayout).publish({1, 100, 1, 1.0});
  });
  failures.expect(killed_by(writer, SIGKILL), "the writer did not die half-way through its record");
  store.publish({0, 200, 2, 2.0});
  store.publish({0, 300, 3, 3.0});
  MetricsRecord r;
  std::int64_t dropped = 0;
  std::vector<std::int64_t> drained;
  while (store.drain_one(r, dropped)) drained.push_back(r.updates);
  failures.expect(drained == std::vector<std::int64_t>{2, 3},
                  "drained " + std::to_string(drained.size()) + " records, expected updates 2 and 3 after the torn one");
  failures.expect(dropped == 1, "dropped " + std::to_string(dropped) + ", expected the torn record");
  return failures.text();
}

TEST(ParameterStore, ARecordTornByItsWritersDeathIsSkippedAndLaterOnesDrain) {
  quadcrl::testing::expect_in_fresh_process(a_torn_metrics_record_is_skipped);
}

// The sync leader's seqlock: a writer that died left the sequence odd; the next publish
// moves past that value and ends even, and every publish gets values of its own.
TEST(PublishSequence, TheNextPublishRepairsADeadWritersOddValue) {
  SyncControl sync;
  const std::uint64_t dead = begin_publish(sync);  // its writer never gets to end_publish
  EXPECT_EQ(dead % 2, 1u);
  const std::uint64_t next = begin_publish(sync);
  EXPECT_EQ(next % 2, 1u);
  EXPECT_GT(next, dead);
  end_publish(sync, next);
  const std::uint64_t repaired = sync.publish_sequence.load();
  EXPECT_EQ(repaired % 2, 0u);
  end_publish(sync, begin_publish(sync));
  EXPECT_GT(sync.publish_sequence.load(), repaired) << "two publishes ended on the same value";
}

TEST(StoreLayout, RejectsAbsurdSizes) {
  EXPECT_THROW((StoreLayout{0, 0, 1, 1}.validate()), std::invalid_argument);
  EXPECT_THROW((StoreLayout{10, 10, 1000, 1}.validate()), std::invalid_argument);
}

// In a child: a 1-MiB tmpfs on /dev/shm, in a mount namespace of its own, and a store of
// 4 MiB made and written. Exits 0 if the creation was refused naming the full /dev/shm.
[[noreturn]] void create_on_a_full_dev_shm() {
  if (::unshare(CLONE_NEWNS) != 0 || ::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0 ||
      ::mount("tmpfs", "/dev/shm", "tmpfs", 0, "size=1m") != 0)
    ::_exit(3);
  const StoreLayout layout{1 << 20, 0, 1, 64, 0, 0};  // θ alone is 4 MiB
  try {
    ParameterStore store = ParameterStore::create("full-dev-shm", layout);
    store.write_theta(std::vector<float>(1 << 20, 1.0f));  // where the pages are wanted
  } catch (const std::system_error& e) {
    std::fputs(e.what(), stderr);
    const bool clear = e.code().value() == ENOSPC && std::string(e.what()).find("/dev/shm is full") != std::string::npos;
    ::_exit(clear && !ParameterStore::remove("full-dev-shm") ? 0 : 4);
  }
  ::_exit(5);
}

// A segment larger than what /dev/shm has left is refused when it is made, with ENOSPC named
// — not a SIGBUS later in whichever process first writes a page that cannot be had.
TEST(ParameterStore, AFullDevShmIsOneClearErrorAtCreation) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root: it mounts a 1-MiB tmpfs on /dev/shm in a mount namespace of its own";
  EXPECT_EXIT(create_on_a_full_dev_shm(), ::testing::ExitedWithCode(0), "/dev/shm is full");
}

}  // namespace
}  // namespace quadcrl::shm
