// Sync mode's promise: N workers that each hold a part of a batch and reduce through shared
// memory take the same TRPO step and fit the same value function as a serial update on the
// concatenated batch — up to float rounding — and agree with each other bit for bit.
#include <mutex>
#include <random>

#include <gtest/gtest.h>

#include "policy/trpo/gae.hpp"
#include "policy/networks/observation_normalizer.hpp"
#include "policy/trpo/trpo.hpp"
#include "policy/networks/value_function.hpp"
#include "test/shm/sync_threads.hpp"
#include "workers/sync_reducer.hpp"

namespace quadcrl::policy {
namespace {

constexpr int kObservations = 3, kActions = 2, kSteps = 15, kSequences = 6;

// Ragged episodes: sequence j holds an episode start at step j % 4 + 5 and padding after
// step kSteps − j, so the parts differ in what they contain.
PolicyBatch ragged_batch() {
  PolicyBatch b;
  b.steps = kSteps;
  b.batch = kSequences;
  const int n = kSteps * kSequences;
  std::mt19937_64 rng(5);
  std::normal_distribution<float> normal;
  b.observations = Matrix<float>::NullaryExpr(kObservations, n, [&] { return normal(rng); });
  b.actions = Matrix<float>::NullaryExpr(kActions, n, [&] { return normal(rng); });
  for (int t = 0; t < kSteps; ++t)
    for (int j = 0; j < kSequences; ++j) {
      b.continues.push_back(t == 0 || t == j % 4 + 5 ? 0.0f : 1.0f);
      b.weights.push_back(t < kSteps - j ? 1.0f : 0.0f);
      const int k = t * kSequences + j;
      b.advantages.push_back(b.actions(0, k) - 0.5f * b.actions(1, k) + 0.3f * b.observations(0, k));
    }
  return b;
}

// Sequences [first, first + count) of a time-major batch.
PolicyBatch sequences(const PolicyBatch& b, int first, int count) {
  PolicyBatch out;
  out.steps = b.steps;
  out.batch = count;
  out.observations.resize(b.observations.rows(), b.steps * count);
  out.actions.resize(b.actions.rows(), b.steps * count);
  for (int t = 0; t < b.steps; ++t)
    for (int j = 0; j < count; ++j) {
      const int from = t * b.batch + first + j, to = t * count + j;
      out.observations.col(to) = b.observations.col(from);
      out.actions.col(to) = b.actions.col(from);
      out.continues.push_back(b.continues[from]);
      out.weights.push_back(b.weights[from]);
      out.advantages.push_back(b.advantages[from]);
    }
  return out;
}

PolicySpec small_lstm() { return {Trunk::kLstm, kObservations, kActions, 12, 10, SigmaHead::kSoftplus, 0.5, 1e-3}; }

float max_abs_difference(const std::vector<float>& a, const std::vector<float>& b) {
  float m = 0;
  for (std::size_t k = 0; k < a.size(); ++k) m = std::max(m, std::abs(a[k] - b[k]));
  return m;
}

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
  const PolicyBatch batch = ragged_batch();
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
  const PolicyBatch batch = ragged_batch();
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
  const PolicyBatch batch = ragged_batch();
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
