#include "workers/concurrent/worker_process.hpp"

#include <unistd.h>

#include <random>
#include <string>

#include <gtest/gtest.h>

#include "test/allocation_counter.hpp"

namespace quadcrl::workers {
namespace {

Eigen::MatrixXd observations(int size, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(3.0, 2.0);
  return Eigen::MatrixXd::NullaryExpr(size, n, [&] { return normal(rng); });
}

// Every worker process takes the statistics' cross-process mutex: it must hold it only to
// copy or merge, so nothing may allocate in there (nor around it here).
TEST(WorkerStatistics, CopiedAndMergedWithoutAllocating) {
  const int size = 11;
  const shm::StoreLayout layout{16, 16, 1, 16, size};
  shm::ParameterStore store = shm::ParameterStore::create("test-statistics-" + std::to_string(::getpid()), layout);
  policy::ObservationNormalizer local(size), loaded(size);
  local.update(observations(size, 400, 1));
  EXPECT_EQ(quadcrl::testing::allocations_during([&] { store_statistics(store, local); }), 0);
  EXPECT_EQ(quadcrl::testing::allocations_during([&] { load_statistics(store, loaded); }), 0);
  EXPECT_EQ(loaded.mean(), local.mean());

  const Eigen::MatrixXd batch = observations(size, 300, 2);
  policy::ObservationMoments moments;
  moments.compute(batch);
  EXPECT_EQ(quadcrl::testing::allocations_during([&] { merge_statistics(store, moments); }), 0);
  // The merge is the normaliser's own update, up to rounding.
  local.update(batch);
  load_statistics(store, loaded);
  EXPECT_DOUBLE_EQ(loaded.count(), local.count());
  EXPECT_LT((loaded.mean() - local.mean()).norm(), 1e-12 * local.mean().norm());
  EXPECT_LT((loaded.sum_of_squares() - local.sum_of_squares()).norm(), 1e-12 * local.sum_of_squares().norm());
}

}  // namespace
}  // namespace quadcrl::workers
