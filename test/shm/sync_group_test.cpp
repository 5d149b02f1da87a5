// The sync group's barrier and allreduce with real threads on a real segment: identical sums
// in every worker, aborted rounds, stale arrivals, bounds.
#include "shm/sync_group.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "test/shm/sync_threads.hpp"

namespace quadcrl::shm {
namespace {

TEST(SyncGroup, AllreduceGivesEveryWorkerTheSameExactSum) {
  const int n = 3, size = 1000;
  std::vector<std::vector<double>> results(n);
  run_sync_threads("sum", n, size, [&](int w, SyncGroup& group) {
    for (int round = 0; round < 20; ++round) {  // buffers are reused round after round
      std::vector<double> v(size);
      for (int k = 0; k < size; ++k) v[k] = std::pow(10.0, (w * 7 + k) % 11 - 5) * (round + 1);
      group.sum(v);
      results[w] = v;
    }
  });
  for (int k = 0; k < size; ++k) {
    double expected = 0;
    for (int w = 0; w < n; ++w) expected += std::pow(10.0, (w * 7 + k) % 11 - 5) * 20;
    ASSERT_NEAR(results[0][k], expected, 1e-12 * std::abs(expected));
  }
  EXPECT_EQ(results[0], results[1]);  // bit-identical, so control flow stays in lockstep
  EXPECT_EQ(results[0], results[2]);
}

TEST(SyncGroup, AbortThrowsInWaitersAndTheGroupRejoins) {
  const std::string job = "abort-" + std::to_string(::getpid());
  const StoreLayout layout{1, 0, 2, 16, 0, 4};
  ParameterStore owner = ParameterStore::create(job, layout);
  std::atomic<int> aborted{0}, passed{0};
  std::thread waiter([&] {
    ParameterStore store = ParameterStore::attach(job, layout);
    SyncGroup group(store, 0);
    try {
      group.rejoin();  // worker 1 never comes: only the abort ends this wait
    } catch (const SyncAborted&) {
      ++aborted;
    }
    group.rejoin();
    ++passed;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(aborted.load(), 0);
  abort_sync_round(owner, 0);
  // The "respawned" worker 1 joins the new epoch.
  SyncGroup replacement(owner, 1);
  replacement.rejoin();
  waiter.join();
  EXPECT_EQ(aborted.load(), 1);
  EXPECT_EQ(passed.load(), 1);
  EXPECT_TRUE(replacement.leader() == false);  // the abort named worker 0
}

TEST(SyncGroup, AnArrivalFromAnAbortedRoundIsRefused) {
  const std::string job = "stale-" + std::to_string(::getpid());
  ParameterStore owner = ParameterStore::create(job, {1, 0, 2, 16, 0, 4});
  SyncGroup group(owner, 0);
  abort_sync_round(owner, 1);  // the epoch moves on while this worker is not looking
  EXPECT_THROW(group.barrier(), SyncAborted);
  EXPECT_EQ(owner.sync_control().barrier.load() & 0xffff, 0u);  // it was not counted
  EXPECT_EQ(owner.sync_control().leader.load(), 1);
}

TEST(SyncGroup, WaitingKeepsTheHeartbeat) {
  const std::string job = "beat-" + std::to_string(::getpid());
  const StoreLayout layout{1, 0, 2, 16, 0, 4};
  ParameterStore owner = ParameterStore::create(job, layout);
  const std::int64_t start = monotonic_ns();
  std::thread late([&] {
    ParameterStore store = ParameterStore::attach(job, layout);
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    SyncGroup(store, 1).rejoin();
  });
  SyncGroup(owner, 0).rejoin();  // waits ≈ 400 ms
  late.join();
  // steady_clock is CLOCK_MONOTONIC on Linux, the clock of the heartbeats.
  EXPECT_GT(owner.slot(0).heartbeat_ns.load() - start, 200'000'000);
}

TEST(SyncGroup, RefusesAStoreWithoutBuffersAndOversizedSums) {
  const std::string job = "bounds-" + std::to_string(::getpid());
  ParameterStore plain = ParameterStore::create(job, {1, 0, 1, 16, 0, 0});
  EXPECT_THROW(SyncGroup(plain, 0), std::invalid_argument);
  run_sync_threads("big", 1, 4, [](int, SyncGroup& group) {
    std::vector<double> v(5);
    EXPECT_THROW(group.sum(v), std::invalid_argument);
  });
}

}  // namespace
}  // namespace quadcrl::shm
