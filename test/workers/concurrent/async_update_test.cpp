// The rules by which an asynchronous worker's change enters the shared θ and φ
// (workers/concurrent/async_update.hpp): each driven through a real store with chosen versions, and the
// split trust region checked on the steps of a real two-worker job.
#include "workers/concurrent/async_update.hpp"

#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "workers/supervision/job_runner.hpp"

namespace quadcrl::workers {
namespace {

constexpr int kObservations = 3;

// A store of two workers with θ = 1, 1, 1, 1 and φ = 2, 2 and empty statistics.
shm::ParameterStore two_worker_store(const std::string& name) {
  shm::ParameterStore store = shm::ParameterStore::create(name + "-" + std::to_string(::getpid()), {4, 2, 2, 16, kObservations});
  store.write_theta(std::vector<float>(4, 1.0f));
  store.write_phi(std::vector<float>(2, 2.0f));
  return store;
}

std::vector<float> theta_of(const shm::ParameterStore& store) {
  std::vector<float> out(store.layout().theta_count);
  store.read_theta(out);
  return out;
}

std::vector<float> phi_of(const shm::ParameterStore& store) {
  std::vector<float> out(store.layout().phi_count);
  store.read_phi(out);
  return out;
}

double statistics_count(shm::ParameterStore& store) {
  double n = 0.0;
  store.with_statistics([&](double& count, std::span<double>, std::span<double>) { n = count; });
  return n;
}

// A worker that loaded θ = 1, φ = 2 at `start_version` and ended at θ + 0.5, φ − 1 after a
// batch of 10 observations.
struct FinishedWorker {
  std::vector<float> theta_start = std::vector<float>(4, 1.0f), theta_end = std::vector<float>(4, 1.5f);
  std::vector<float> phi_start = std::vector<float>(2, 2.0f), phi_end = std::vector<float>(2, 1.0f);
  std::vector<float> theta_delta = std::vector<float>(4), phi_delta = std::vector<float>(2);
  policy::ObservationMoments moments;

  FinishedWorker() { moments.compute(Eigen::MatrixXd::Ones(kObservations, 10)); }

  bool apply(shm::ParameterStore& store, const AsyncUpdateRule& rule, std::int64_t start_version) {
    return apply_async_update(store, rule, store.layout().worker_count,
                              {start_version, theta_start, theta_end, phi_start, phi_end, &moments}, {theta_delta, phi_delta});
  }
};

TEST(AsyncUpdate, ScaledAddsTheChangeOverTheWorkerCount) {
  shm::ParameterStore store = two_worker_store("test-async-scaled");
  FinishedWorker worker;
  EXPECT_TRUE(worker.apply(store, {AsyncUpdate::kScaled, 0}, 0));
  EXPECT_EQ(theta_of(store), std::vector<float>(4, 1.25f));
  EXPECT_EQ(phi_of(store), std::vector<float>(2, 1.5f));
  EXPECT_EQ(statistics_count(store), 10.0);
  EXPECT_EQ(store.version().load(), 1);
}

TEST(AsyncUpdate, SplitKlAndUnscaledAddTheWholeChangeToTheCurrentTheta) {
  for (const AsyncUpdate update : {AsyncUpdate::kSplitKl, AsyncUpdate::kUnscaled}) {
    shm::ParameterStore store = two_worker_store("test-async-whole");
    store.add_theta(std::vector<float>(4, 3.0f));  // another worker's change landed meanwhile
    FinishedWorker worker;
    EXPECT_TRUE(worker.apply(store, {update, 0}, 0));
    EXPECT_EQ(theta_of(store), std::vector<float>(4, 4.5f)) << async_update_name(update);
    EXPECT_EQ(phi_of(store), std::vector<float>(2, 1.0f));
    EXPECT_EQ(store.version().load(), 1);
  }
}

// Staleness = versions applied since the worker loaded θ: k of them are tolerated, k + 1 are
// not, and a refused change leaves θ, φ, the statistics and the version as they were.
TEST(AsyncUpdate, AChangeMoreThanKVersionsOldIsRefusedWhole) {
  shm::ParameterStore store = two_worker_store("test-async-stale");
  const AsyncUpdateRule rule{AsyncUpdate::kUnscaled, 2};
  store.version().store(7);
  FinishedWorker worker;
  EXPECT_FALSE(worker.apply(store, rule, 4));  // 3 versions old
  EXPECT_EQ(theta_of(store), std::vector<float>(4, 1.0f));
  EXPECT_EQ(phi_of(store), std::vector<float>(2, 2.0f));
  EXPECT_EQ(statistics_count(store), 0.0);
  EXPECT_EQ(store.version().load(), 7);

  EXPECT_TRUE(worker.apply(store, rule, 5));  // 2 versions old
  EXPECT_EQ(theta_of(store), std::vector<float>(4, 1.5f));
  EXPECT_EQ(statistics_count(store), 10.0);
  EXPECT_EQ(store.version().load(), 8);
}

TEST(AsyncUpdate, WithoutAStalenessLimitAnyChangeIsApplied) {
  shm::ParameterStore store = two_worker_store("test-async-any");
  store.version().store(1000);
  FinishedWorker worker;
  EXPECT_TRUE(worker.apply(store, {AsyncUpdate::kScaled, 0}, 0));
  EXPECT_EQ(store.version().load(), 1001);
}

TEST(AsyncUpdate, OnlySplitKlDividesTheTrustRegion) {
  policy::TrpoConfig job;
  job.max_kl = 0.02;
  EXPECT_DOUBLE_EQ(worker_trpo_config(job, {AsyncUpdate::kSplitKl, 0}, 4).max_kl, 0.005);
  EXPECT_DOUBLE_EQ(worker_trpo_config(job, {AsyncUpdate::kScaled, 0}, 4).max_kl, 0.02);
  EXPECT_DOUBLE_EQ(worker_trpo_config(job, {AsyncUpdate::kUnscaled, 0}, 4).max_kl, 0.02);
}

// The mean KL of every step two split_kl workers took on the cart-pole (the metrics records
// they published) is within δ/2, and some steps use most of it (the bound is what limits them).
TEST(AsyncUpdate, SplitKlWorkersStepWithinDeltaOverN) {
  WorkerJobConfig job;
  job.trainer.task = "cartpole";
  job.trainer.network = policy::Trunk::kMlp;
  job.trainer.batch_steps = 1000;
  job.workers = 2;
  job.async_update = {AsyncUpdate::kSplitKl, 0};
  job.budget = {12'000, 0.0, 1000, 1, 0, 1};
  job.job_id = "test-async-split-" + std::to_string(::getpid());
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  RunSignals signals;
  double max_kl = 0.0;
  int updates = 0;
  run_worker_training(
      job, std::nullopt, dir, signals,
      [&](const UpdateReport& r) {
        max_kl = std::max(max_kl, r.trpo.kl);
        ++updates;
      },
      [](const std::string&) {});
  std::filesystem::remove_all(dir);
  const double bound = job.trainer.trpo.max_kl / 2;
  EXPECT_GE(updates, 10);
  EXPECT_LE(max_kl, bound * (1 + 1e-6));
  EXPECT_GT(max_kl, bound / 2);
}

}  // namespace
}  // namespace quadcrl::workers
