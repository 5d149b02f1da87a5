// The sync group's barrier and allreduce with real threads on a real segment: identical sums
// in every worker, aborted rounds, stale arrivals, bounds, and a group with a proxy.
#include "shm/sync_group.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/clock.hpp"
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

// Two workers and a proxy that makes 10·x + 1 of the host's sum x (as a proxy makes the sum
// over every host of it). Each round is a plain barrier and a sum, so a worker released from
// the barrier announces its sum while the proxy may not have looked at the barrier's yet:
// only the announcement's generation tells the proxy that the barrier was not the sum's.
TEST(SyncGroup, AProxyHandsEveryWorkerWhatItMadeOfTheHostsSum) {
  const std::string job = "proxy-" + std::to_string(::getpid());
  const StoreLayout layout{1, 0, 3, 16, 0, 2};
  ParameterStore owner = ParameterStore::create(job, layout);
  add_sync_proxy(owner);
  std::atomic<bool> workers_done{false};
  std::thread proxy([&] {
    ParameterStore store = ParameterStore::attach(job, layout);
    SyncGroup group(store, 2, &workers_done);
    group.rejoin();
    try {
      for (;;)
        group.serve_as_proxy([](std::span<double> sum) {
          for (double& x : sum) x = 10 * x + 1;
        });
    } catch (const SyncCancelled&) {
    }
  });
  std::atomic<int> wrong{0};
  std::vector<std::thread> workers;
  for (int w = 0; w < 2; ++w)
    workers.emplace_back([&, w] {
      ParameterStore store = ParameterStore::attach(job, layout);
      SyncGroup group(store, w);
      group.rejoin();
      for (int round = 0; round < 2000; ++round) {
        group.barrier();
        double v[2] = {w + 1.0, static_cast<double>(round)};
        group.sum(v);
        if (v[0] != 10 * 3.0 + 1 || v[1] != 10 * 2.0 * round + 1) wrong.fetch_add(1);
      }
    });
  for (std::thread& t : workers) t.join();
  workers_done.store(true);
  proxy.join();
  EXPECT_EQ(wrong.load(), 0);
}

// What `f` throws as std::invalid_argument; empty if it throws nothing.
template <class F>
std::string refusal_of(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(SyncGroup, RefusesAStoreWithoutBuffersAndOversizedSums) {
  const std::string job = "bounds-" + std::to_string(::getpid());
  ParameterStore plain = ParameterStore::create(job, {1, 0, 1, 16, 0, 0});
  EXPECT_EQ(refusal_of([&] { SyncGroup group(plain, 0); }), "sync group: the store has no sync buffers");
  run_sync_threads("big", 1, 4, [](int, SyncGroup& group) {
    std::vector<double> fits(4), over(5);
    EXPECT_EQ(refusal_of([&] { group.sum(fits); }), "");
    EXPECT_EQ(refusal_of([&] { group.sum(over); }), "sync group: 5 values exceed the sync buffer");
  });
}

}  // namespace
}  // namespace quadcrl::shm
