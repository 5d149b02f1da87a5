// Behaviour cloning on a synthetic demonstration: a teacher whose action is a smooth function
// of the observation, cloned by L-BFGS into an MLP and an LSTM policy.
#include "policy/behaviour_cloning.hpp"

#include <random>

#include <gtest/gtest.h>

namespace quadcrl::policy {
namespace {

// `batch` sequences of `steps` steps; the teacher answers 0.5·tanh(o₀ + 0.5·o₁) and 0.3·o₂.
DemonstrationBatch teacher_batch(int steps, int batch, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal;
  DemonstrationBatch b;
  b.steps = steps;
  b.batch = batch;
  const int n = steps * batch;
  b.observations = Matrix<float>::NullaryExpr(3, n, [&] { return normal(rng); });
  b.actions.resize(2, n);
  for (int k = 0; k < n; ++k) {
    b.actions(0, k) = 0.5f * std::tanh(b.observations(0, k) + 0.5f * b.observations(1, k));
    b.actions(1, k) = 0.3f * b.observations(2, k);
    b.continues.push_back(k < batch ? 0.0f : 1.0f);
    b.weights.push_back(1.0f);
  }
  return b;
}

class BehaviourCloning : public ::testing::TestWithParam<Trunk> {};

TEST_P(BehaviourCloning, LowersTheHeldOutActionErrorAndKeepsSigma) {
  const PolicySpec spec{
      GetParam(), 3, 2, 16, 16, GetParam() == Trunk::kLstm ? SigmaHead::kSoftplus : SigmaHead::kStateIndependent, 0.5, 1e-3};
  const GaussianPolicy<float> policy(spec);
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 3);
  const std::vector<float> untrained = theta;
  const DemonstrationBatch train = teacher_batch(20, 16, 1), held_out = teacher_batch(20, 8, 2);

  const CloningStats stats = clone_mean_action(policy, theta, train, {.max_iterations = 100});
  EXPECT_LT(stats.loss_after, 0.1 * stats.loss_before);
  const double before = mean_action_error(policy, untrained.data(), held_out);
  const double after = mean_action_error(policy, theta.data(), held_out);
  EXPECT_LT(after, 0.2 * before) << "untrained " << before << ", cloned " << after;

  PolicyCache<float> cache;
  policy.evaluate(theta.data(), held_out.observations, held_out.steps, held_out.batch, held_out.continues, nullptr, cache);
  EXPECT_NEAR(cache.sigma.mean(), spec.initial_sigma, 0.05) << "cloning keeps the exploration of a fresh policy";
}

INSTANTIATE_TEST_SUITE_P(BothTrunks, BehaviourCloning, ::testing::Values(Trunk::kMlp, Trunk::kLstm),
                         [](const auto& info) { return trunk_name(info.param); });

TEST(BehaviourCloning, RefusesABatchOfOtherSizes) {
  const GaussianPolicy<float> policy(mlp_policy(4, 2));
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 1);
  EXPECT_THROW(clone_mean_action(policy, theta, teacher_batch(5, 2, 1), {}), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::policy
