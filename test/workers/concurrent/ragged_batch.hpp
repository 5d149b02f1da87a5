// The batch and helpers of the sync tests (test/workers/concurrent/sync_reducer_test.cpp, and across
// ranks test/workers/mpi/mpi_sync_update_test.cpp): a small time-major batch whose sequences
// differ, the parts of it each worker holds, and a small LSTM policy.
#pragma once

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "policy/networks/gaussian_policy.hpp"
#include "policy/trpo/trpo.hpp"

namespace quadcrl::policy {

inline constexpr int kObservations = 3, kActions = 2, kSteps = 15, kSequences = 6;

// Ragged episodes: sequence j holds an episode start at step j % 4 + 5 and padding after
// step kSteps − j, so the parts differ in what they contain.
inline PolicyBatch ragged_batch(int sequence_count) {
  PolicyBatch b;
  b.steps = kSteps;
  b.batch = sequence_count;
  const int n = kSteps * sequence_count;
  std::mt19937_64 rng(5);
  std::normal_distribution<float> normal;
  b.observations = Matrix<float>::NullaryExpr(kObservations, n, [&] { return normal(rng); });
  b.actions = Matrix<float>::NullaryExpr(kActions, n, [&] { return normal(rng); });
  for (int t = 0; t < kSteps; ++t)
    for (int j = 0; j < sequence_count; ++j) {
      b.continues.push_back(t == 0 || t == j % 4 + 5 ? 0.0f : 1.0f);
      b.weights.push_back(t < kSteps - j ? 1.0f : 0.0f);
      const int k = t * sequence_count + j;
      b.advantages.push_back(b.actions(0, k) - 0.5f * b.actions(1, k) + 0.3f * b.observations(0, k));
    }
  return b;
}

// Sequences [first, first + count) of a time-major batch.
inline PolicyBatch sequences(const PolicyBatch& b, int first, int count) {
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

inline PolicySpec small_lstm() { return {Trunk::kLstm, kObservations, kActions, 12, 10, SigmaHead::kSoftplus, 0.5, 1e-3}; }

inline float max_abs_difference(const std::vector<float>& a, const std::vector<float>& b) {
  float m = 0;
  for (std::size_t k = 0; k < a.size(); ++k) m = std::max(m, std::abs(a[k] - b[k]));
  return m;
}

}  // namespace quadcrl::policy
