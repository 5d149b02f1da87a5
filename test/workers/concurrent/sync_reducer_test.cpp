// Sync mode's promise: N workers that each hold a part of a batch and reduce through shared
// memory take the same TRPO step and fit the same value function as a serial update on the
// concatenated batch — up to float rounding — and agree with each other bit for bit.
#include <mutex>

#include <gtest/gtest.h>

#include "policy/networks/observation_normalizer.hpp"
#include "policy/networks/value_function.hpp"
#include "policy/trpo/gae.hpp"
#include "policy/trpo/trpo.hpp"
#include "test/shm/sync_threads.hpp"
#include "test/workers/concurrent/ragged_batch.hpp"
#include "workers/concurrent/sync_reducer.hpp"

namespace quadcrl::policy {
namespace {

// Runs `update(part, reducer)` on `workers` parts in a real sync group; returns each
// worker's result.
template <class Update>
std::vector<std::vector<float>> in_sync_group(const char* id, const PolicyBatch& batch, int workers, Update update) {
  std::vector<std::vector<float>> results(workers);
  const int per_worker = batch.batch / workers;
  shm::run_sync_threads(id, workers, 4096, [&](int w, shm::SyncGroup& group) {
    workers::SyncReducer reducer(group);
    results[w] = update(sequences(batch, w * per_worker, per_worker), &reducer);
  });
  return results;
}

class SyncUpdate : public testing::TestWithParam<int> {};  // the Fisher subsample k

TEST_P(SyncUpdate, TrpoStepEqualsTheSerialStepOnTheConcatenatedBatch) {
  const PolicyBatch batch = ragged_batch(kSequences);
  const GaussianPolicy<float> policy(small_lstm());
  std::vector<float> theta0(policy.parameter_count());
  policy.initialize(theta0, 7);
  TrpoConfig config;
  config.fisher_subsample = GetParam();  // 3: sequences 0 and 3, the first of each half
  auto step = [&](const PolicyBatch& part, Reducer* reducer) {
    std::vector<float> theta = theta0;
    EXPECT_TRUE(trpo_update(policy, theta, part, config, reducer).accepted);
    return theta;
  };
  const std::vector<float> serial = step(batch, nullptr);
  const auto parts = in_sync_group("trpo", batch, 2, step);
  EXPECT_EQ(parts[0], parts[1]);
  const float step_size = max_abs_difference(serial, theta0);
  ASSERT_GT(step_size, 1e-3f);
  EXPECT_LT(max_abs_difference(parts[0], serial), 1e-3f * step_size);
}

INSTANTIATE_TEST_SUITE_P(FisherSubsample, SyncUpdate, testing::Values(1, 3));

TEST(SyncUpdate, ValueFitEqualsTheSerialFit) {
  const PolicyBatch batch = ragged_batch(kSequences);
  const ValueFunction value({Trunk::kLstm, kObservations, 12, 10, 1});
  std::vector<float> phi0(value.parameter_count());
  value.initialize(phi0, 8);
  ValueFitConfig config;
  config.max_iterations = 5;
  auto fit = [&](const PolicyBatch& part, Reducer* reducer) {
    std::vector<float> phi = phi0;
    const ValueBatch vb{part.observations, part.steps, part.batch, part.continues, part.weights, part.advantages, {}};
    value.fit(phi, vb, config, reducer);
    return phi;
  };
  const std::vector<float> serial = fit(batch, nullptr);
  const auto parts = in_sync_group("value", batch, 3, fit);
  EXPECT_EQ(parts[0], parts[1]);
  EXPECT_EQ(parts[0], parts[2]);
  EXPECT_LT(max_abs_difference(parts[0], serial), 1e-3f * max_abs_difference(serial, phi0));
}

TEST(SyncUpdate, AdvantagesAndObservationStatisticsAreNormalisedOverTheWholeBatch) {
  const PolicyBatch batch = ragged_batch(kSequences);
  std::vector<float> serial = batch.advantages;
  normalize_weighted(serial, batch.weights);
  ObservationNormalizer serial_stats(kObservations);
  serial_stats.update(batch.observations.cast<double>());
  std::mutex mutex;
  std::vector<ObservationNormalizer> stats;
  const auto parts = in_sync_group("moments", batch, 2, [&](const PolicyBatch& part, Reducer* reducer) {
    std::vector<float> a = part.advantages;
    normalize_weighted(a, part.weights, reducer);
    ObservationNormalizer s(kObservations);
    s.update(part.observations.cast<double>(), reducer);
    const std::lock_guard lock(mutex);
    stats.push_back(s);
    return a;
  });
  for (int k = 0; k < kSteps * 3; ++k) {  // worker 0 holds sequences 0–2
    const int t = k / 3, j = k % 3;
    ASSERT_NEAR(parts[0][k], serial[t * kSequences + j], 1e-5) << k;
  }
  for (const ObservationNormalizer& s : stats) {
    EXPECT_DOUBLE_EQ(s.count(), serial_stats.count());
    EXPECT_LT((s.mean() - serial_stats.mean()).norm(), 1e-12);
    EXPECT_LT((s.sum_of_squares() - serial_stats.sum_of_squares()).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace quadcrl::policy
