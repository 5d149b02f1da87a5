// Sync mode across hosts: 2 ranks × 2 workers, each rank's workers in a real sync group whose
// proxy takes its sums across the ranks over MPI (TCP on loopback), take the TRPO step, fit
// the value function and normalise advantages and observations as a serial update on the
// concatenated batch does — up to float rounding — and all four agree bit for bit.
//
// The test runs its own program under mpirun (MpiSyncUpdateInAChild: each rank writes what
// its workers computed into a folder) and compares the four workers' results here.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "policy/networks/observation_normalizer.hpp"
#include "policy/networks/value_function.hpp"
#include "policy/trpo/gae.hpp"
#include "shm/sync_group.hpp"
#include "test/workers/concurrent/ragged_batch.hpp"
#include "test/workers/mpi/mpirun.hpp"
#include "workers/concurrent/sync_reducer.hpp"
#include "workers/mpi/mpi_proxy.hpp"

namespace quadcrl::policy {
namespace {

namespace fs = std::filesystem;

constexpr int kRanks = 2, kWorkersPerRank = 2, kWorkers = kRanks * kWorkersPerRank, kBatchSequences = 8;

// One worker's results: θ after a TRPO step, φ after a value fit, its normalised advantages
// and the normaliser's statistics, all from its part of the batch.
struct WorkerResult {
  std::vector<float> theta, phi, advantages;
  std::vector<double> statistics;  // count, mean, sum of squares
};

GaussianPolicy<float> test_policy() { return GaussianPolicy<float>(small_lstm()); }
ValueFunction test_value() { return ValueFunction({Trunk::kLstm, kObservations, 12, 10, 1}); }

std::vector<float> initial(std::int64_t count, std::uint64_t seed, bool policy) {
  std::vector<float> v(count);
  if (policy)
    test_policy().initialize(v, seed);
  else
    test_value().initialize(v, seed);
  return v;
}

WorkerResult update(const PolicyBatch& part, Reducer* reducer) {
  WorkerResult r;
  r.theta = initial(test_policy().parameter_count(), 7, true);
  TrpoConfig trpo;
  trpo.fisher_subsample = 1;  // every sequence: a subsample's sequences would depend on the split
  EXPECT_TRUE(trpo_update(test_policy(), r.theta, part, trpo, reducer).accepted);
  r.phi = initial(test_value().parameter_count(), 8, false);
  ValueFitConfig fit;
  fit.max_iterations = 5;
  test_value().fit(r.phi, {part.observations, part.steps, part.batch, part.continues, part.weights, part.advantages, {}}, fit,
                   reducer);
  r.advantages = part.advantages;
  normalize_weighted(r.advantages, part.weights, reducer);
  ObservationNormalizer stats(kObservations);
  stats.update(part.observations.cast<double>(), reducer);
  r.statistics.push_back(stats.count());
  for (int i = 0; i < kObservations; ++i) r.statistics.push_back(stats.mean()[i]);
  for (int i = 0; i < kObservations; ++i) r.statistics.push_back(stats.sum_of_squares()[i]);
  return r;
}

template <class T>
void write_vector(std::ofstream& out, const std::vector<T>& v) {
  const std::size_t n = v.size();
  out.write(reinterpret_cast<const char*>(&n), sizeof n);
  out.write(reinterpret_cast<const char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
}

template <class T>
std::vector<T> read_vector(std::ifstream& in) {
  std::size_t n = 0;
  in.read(reinterpret_cast<char*>(&n), sizeof n);
  std::vector<T> v(n);
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(n * sizeof(T)));
  return v;
}

fs::path result_file(const fs::path& dir, int worker) { return dir / ("worker" + std::to_string(worker)); }

void save(const fs::path& file, const WorkerResult& r) {
  std::ofstream out(file, std::ios::binary);
  write_vector(out, r.theta), write_vector(out, r.phi), write_vector(out, r.advantages), write_vector(out, r.statistics);
}

WorkerResult load(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  WorkerResult r;
  r.theta = read_vector<float>(in), r.phi = read_vector<float>(in), r.advantages = read_vector<float>(in);
  r.statistics = read_vector<double>(in);
  return r;
}

// One rank's side, under mpirun: its two workers are threads in a sync group with the MPI
// proxy as the group's third member; each writes its result to $QUADCRL_MPI_TEST_DIR.
TEST(MpiSyncUpdateInAChild, EveryWorkerUpdatesOnItsPart) {
  const char* dir = std::getenv("QUADCRL_MPI_TEST_DIR");
  if (!dir) GTEST_SKIP() << "run by MpiSyncUpdate under mpirun";
  const workers::MpiSession mpi;
  const workers::MpiWorld& world = mpi.world();
  ASSERT_EQ(world.size, kRanks);
  const shm::StoreLayout layout{1, 0, kWorkersPerRank + 1, 16, 0, 4096};
  const std::string job = "test-mpi-sync-" + std::to_string(world.rank) + "-" + std::to_string(::getpid());
  shm::ParameterStore owner = shm::ParameterStore::create(job, layout);
  shm::add_sync_proxy(owner);
  workers::MpiProxy proxy(job, layout, world, {.sync = true, .workers = kWorkersPerRank, .max_steps = 0, .peer_timeout_s = 30});
  const PolicyBatch batch = ragged_batch(kBatchSequences);
  const int per_worker = kBatchSequences / kWorkers;
  std::vector<std::thread> threads;
  for (int w = 0; w < kWorkersPerRank; ++w)
    threads.emplace_back([&, w] {
      shm::ParameterStore store = shm::ParameterStore::attach(job, layout);
      shm::SyncGroup group(store, w);
      group.rejoin();
      workers::SyncReducer reducer(group);
      const int worker = world.rank * kWorkersPerRank + w;
      save(result_file(dir, worker), update(sequences(batch, worker * per_worker, per_worker), &reducer));
    });
  for (std::thread& t : threads) t.join();
  proxy.finish();
  EXPECT_EQ(proxy.error(), "");
}

float step_of(const std::vector<float>& after, const std::vector<float>& before) { return max_abs_difference(after, before); }

TEST(MpiSyncUpdate, TwoRanksOfTwoWorkersTakeTheSerialUpdateBitIdentically) {
  const fs::path dir = test::made_dir("mpi_sync_update");
  const test::ScopedEnvironment where("QUADCRL_MPI_TEST_DIR", dir.string());
  const test::MpirunOutcome run = test::run_mpirun(
      {"-np", std::to_string(kRanks), fs::read_symlink("/proc/self/exe").string(), "--gtest_filter=MpiSyncUpdateInAChild.*"},
      dir / "mpirun.log", 60.0);
  ASSERT_TRUE(run.ended) << run.log;
  ASSERT_EQ(run.exit_code, 0) << run.log;
  const WorkerResult serial = update(ragged_batch(kBatchSequences), nullptr);
  const WorkerResult first = load(result_file(dir, 0));
  for (int w = 1; w < kWorkers; ++w) {
    const WorkerResult r = load(result_file(dir, w));
    EXPECT_EQ(r.theta, first.theta) << "worker " << w;
    EXPECT_EQ(r.phi, first.phi) << "worker " << w;
    EXPECT_EQ(r.statistics, first.statistics) << "worker " << w;
  }
  const std::vector<float> theta0 = initial(first.theta.size(), 7, true), phi0 = initial(first.phi.size(), 8, false);
  ASSERT_GT(step_of(serial.theta, theta0), 1e-3f);
  EXPECT_LT(max_abs_difference(first.theta, serial.theta), 1e-3f * step_of(serial.theta, theta0));
  EXPECT_LT(max_abs_difference(first.phi, serial.phi), 1e-3f * step_of(serial.phi, phi0));
  // Worker w holds sequences [2w, 2w + 2) of every step.
  for (int w = 0; w < kWorkers; ++w) {
    const std::vector<float> advantages = load(result_file(dir, w)).advantages;
    for (std::size_t k = 0; k < advantages.size(); ++k) {
      const int t = static_cast<int>(k) / 2, j = static_cast<int>(k) % 2;
      ASSERT_NEAR(advantages[k], serial.advantages[t * kBatchSequences + 2 * w + j], 1e-5) << "worker " << w << ", " << k;
    }
  }
  EXPECT_DOUBLE_EQ(first.statistics[0], serial.statistics[0]);
  for (std::size_t i = 1; i < serial.statistics.size(); ++i) EXPECT_NEAR(first.statistics[i], serial.statistics[i], 1e-9) << i;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace quadcrl::policy
