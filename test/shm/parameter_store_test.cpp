// The shared-memory store across real processes: permissions, attach checks, stale
// segments of crashed creators, cleanup, lossless and HOGWILD accumulation, the metrics ring.
#include "shm/parameter_store.hpp"

#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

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
      if (mode == Accumulate::kLossless) ASSERT_EQ(v, exact);
      else ASSERT_LE(v, exact);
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

TEST(ParameterStore, SharedStatisticsMergeUnderTheLock) {
  const std::string id = unique_id("stats");
  ParameterStore store = ParameterStore::create(id, kLayout);
  EXPECT_EQ(in_children(4,
                        [&](int) {
                          ParameterStore child = ParameterStore::attach(id, kLayout);
                          for (int k = 0; k < 500; ++k)
                            child.with_statistics([](double& count, std::span<double> mean, std::span<double>) {
                              count += 1.0;  // a read-modify-write that would lose updates unlocked
                              mean[2] += 2.0;
                            });
                        }),
            4);
  store.with_statistics([](double& count, std::span<double> mean, std::span<double> m2) {
    EXPECT_EQ(count, 2000.0);
    EXPECT_EQ(mean[2], 4000.0);
    EXPECT_EQ(m2.size(), 3u);
  });
}

TEST(StoreLayout, RejectsAbsurdSizes) {
  EXPECT_THROW((StoreLayout{0, 0, 1, 1}.validate()), std::invalid_argument);
  EXPECT_THROW((StoreLayout{10, 10, 1000, 1}.validate()), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::shm
