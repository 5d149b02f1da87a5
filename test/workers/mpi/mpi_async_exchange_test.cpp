// Async mode across hosts: 2 ranks, each with its store and its proxy (rank 0 serving, rank 1
// exchanging every ~20 ms over TCP on loopback). Each rank applies 5 updates of +1 to every
// element of θ and φ; both stores come to hold all 10 (θ = φ = 10, version 10), so the
// staleness rule (workers/concurrent/async_update.hpp) counts every host's updates: a change computed
// from θ as it was after the rank's own 5 updates is refused with --async-max-staleness 4 —
// counting this host's updates alone it would be 0 updates old. Rank 1's metrics record reaches
// rank 0's ring renumbered to the job's workers: its worker 0 is the job's worker 1.
//
// The test runs its own program under mpirun (MpiAsyncExchangeInAChild, the ranks' side,
// asserts on each rank) and checks that both ranks passed.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "shm/parameter_store.hpp"
#include "test/workers/mpi/mpirun.hpp"
#include "workers/concurrent/async_update.hpp"
#include "workers/mpi/mpi_proxy.hpp"

namespace quadcrl::workers {
namespace {

namespace fs = std::filesystem;

constexpr int kRanks = 2, kUpdatesPerRank = 5;
constexpr std::int64_t kTheta = 32, kPhi = 8;

// A change of +1 to every element of θ and φ, computed from θ at `start_version`.
bool add_one(shm::ParameterStore& store, const AsyncUpdateRule& rule, std::int64_t start_version) {
  const std::vector<float> theta_start(kTheta, 0.0f), theta_end(kTheta, 1.0f), phi_start(kPhi, 0.0f), phi_end(kPhi, 1.0f);
  std::vector<float> theta_delta(kTheta), phi_delta(kPhi);
  return apply_async_update(store, rule, 1, {start_version, theta_start, theta_end, phi_start, phi_end, nullptr},
                            {theta_delta, phi_delta});
}

// Waits up to `seconds` for `done`.
template <class Done>
bool within(double seconds, Done done) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

TEST(MpiAsyncExchangeInAChild, EveryRankCountsEveryHostsUpdates) {
  const char* dir = std::getenv("QUADCRL_MPI_TEST_DIR");
  if (!dir) GTEST_SKIP() << "run by MpiAsyncExchange under mpirun";
  const MpiSession mpi;
  const MpiWorld& world = mpi.world();
  ASSERT_EQ(world.size, kRanks);
  const shm::StoreLayout layout{kTheta, kPhi, 1, 64, 0, 0};
  const std::string job = "test-mpi-async-" + std::to_string(world.rank) + "-" + std::to_string(::getpid());
  shm::ParameterStore store = shm::ParameterStore::create(job, layout);
  MpiProxy proxy(job, layout, world, {.sync = false, .workers = 1, .max_steps = std::int64_t{1} << 40, .peer_timeout_s = 30});
  if (world.rank == 1) store.publish({.worker = 0, .env_steps = 1, .updates = 1});
  AsyncUpdateRule rule;
  rule.update = AsyncUpdate::kUnscaled;
  for (int k = 0; k < kUpdatesPerRank; ++k) EXPECT_TRUE(add_one(store, rule, store.version().load()));
  EXPECT_TRUE(within(20, [&] { return store.version().load() >= kRanks * kUpdatesPerRank; })) << store.version().load();
  EXPECT_EQ(store.version().load(), kRanks * kUpdatesPerRank);
  std::vector<float> theta(kTheta), phi(kPhi);
  store.read_theta(theta);
  store.read_phi(phi);
  EXPECT_EQ(theta, std::vector<float>(kTheta, 10.0f));
  EXPECT_EQ(phi, std::vector<float>(kPhi, 10.0f));
  rule.max_staleness = kUpdatesPerRank - 1;
  EXPECT_FALSE(add_one(store, rule, kUpdatesPerRank)) << "a change 5 updates old, 0 of this host's, was taken";
  EXPECT_EQ(store.version().load(), kRanks * kUpdatesPerRank);
  if (world.rank == 0) {
    shm::MetricsRecord record;
    std::int64_t dropped = 0;
    EXPECT_TRUE(within(20, [&] { return store.drain_one(record, dropped); })) << "rank 1's record never came";
    EXPECT_EQ(record.worker, 1);
  }
  // Rank 0 ends the exchanges once rank 1 has checked (rank 1's proxy ends when told).
  const fs::path checked = fs::path(dir) / "rank1-checked";
  if (world.rank == 1) std::ofstream(checked) << "ok";
  if (world.rank == 0) {
    EXPECT_TRUE(within(20, [&] { return fs::exists(checked); }));
    store.request_stop();
  }
  proxy.finish();
  EXPECT_EQ(proxy.error(), "");
}

TEST(MpiAsyncExchange, TwoRanksHoldEveryHostsUpdatesAndCountThemForStaleness) {
  const fs::path dir = test::made_dir("mpi_async_exchange");
  const test::ScopedEnvironment where("QUADCRL_MPI_TEST_DIR", dir.string());
  const test::MpirunOutcome run = test::run_mpirun({"-np", std::to_string(kRanks), fs::read_symlink("/proc/self/exe").string(),
                                                    "--gtest_filter=MpiAsyncExchangeInAChild.*", "--gtest_color=no"},
                                                   dir / "mpirun.log", 60.0);
  ASSERT_TRUE(run.ended) << run.log;
  EXPECT_EQ(run.exit_code, 0) << run.log;
  std::size_t passed = 0;
  for (std::size_t at = run.log.find("[       OK ] MpiAsyncExchangeInAChild."); at != std::string::npos;
       at = run.log.find("[       OK ] MpiAsyncExchangeInAChild.", at + 1))
    ++passed;
  EXPECT_EQ(passed, 2u) << run.log;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace quadcrl::workers
