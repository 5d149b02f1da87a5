#include "policy/trpo/trpo.hpp"

#include <random>

#include <gtest/gtest.h>

#include "policy/trpo/conjugate_gradient.hpp"
#include "test/allocation_counter.hpp"

namespace quadcrl::policy {
namespace {

TEST(ConjugateGradient, SolvesARandomSpdSystem) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> normal;
  const int n = 30;
  const Eigen::MatrixXd m = Eigen::MatrixXd::NullaryExpr(n, n, [&] { return normal(rng); });
  const Eigen::MatrixXd a = m * m.transpose() + 0.5 * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd b = Eigen::VectorXd::NullaryExpr(n, [&] { return normal(rng); });
  CgResult r;
  conjugate_gradient([&](const Eigen::VectorXd& p, Eigen::VectorXd& out) { out = a * p; }, b, 200, r, 1e-20);
  EXPECT_LT((a * r.x - b).norm(), 1e-8 * b.norm());
  EXPECT_LE(r.iterations, 200);
}

// Random observations and actions in `batch` sequences of `steps` steps; the advantages reward
// positive first actions. With `restarts`, episodes also start inside the sequences and some
// samples are padding, as rollouts pack them.
PolicyBatch random_batch(int observations, int actions, int steps, int batch, std::uint64_t seed, bool restarts = false) {
  PolicyBatch b;
  b.steps = steps;
  b.batch = batch;
  const int n = b.steps * b.batch;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal;
  b.observations = Matrix<float>::NullaryExpr(observations, n, [&] { return normal(rng); });
  b.actions = Matrix<float>::NullaryExpr(actions, n, [&] { return normal(rng); });
  for (int k = 0; k < n; ++k) {
    b.continues.push_back(k < b.batch || (restarts && k % 61 == 0) ? 0.0f : 1.0f);
    b.weights.push_back(restarts && k % 17 == 0 ? 0.0f : 1.0f);
    b.advantages.push_back(b.actions(0, k) > 0 ? 1.0f : -1.0f);  // reward positive actions
  }
  return b;
}

PolicyBatch make_batch(std::uint64_t seed) { return random_batch(3, 1, 20, 2, seed); }

PolicySpec small_policy() { return {Trunk::kMlp, 3, 1, 8, 8, SigmaHead::kStateIndependent, 0.5, 1e-3}; }

TEST(Trpo, StepImprovesTheSurrogateWithinTheKlBound) {
  const PolicyBatch b = make_batch(2);
  GaussianPolicy<float> policy(small_policy());
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 3);
  const std::vector<float> before = theta;
  TrpoConfig config;
  const TrpoStats s = trpo_update(policy, theta, b, config);
  ASSERT_TRUE(s.accepted);
  EXPECT_GT(s.surrogate_gain, 0.0);
  EXPECT_LE(s.kl, config.max_kl);
  EXPECT_GT(s.kl, 0.1 * config.max_kl);  // the step uses the trust region, it is not tiny
  EXPECT_NE(theta, before);
  EXPECT_EQ(s.cg_iterations, config.cg_iterations);
}

TEST(Trpo, LineSearchRejectsAStepThatBreaksTheKlBound) {
  // The Fisher matrix of the subsample sees only sequence 0, whose observations are zero:
  // it cannot measure curvature along the input weights, so the full step is far too long.
  PolicyBatch b = make_batch(4);
  for (int t = 0; t < b.steps; ++t) b.observations.col(t * b.batch).setZero();
  GaussianPolicy<float> policy(small_policy());
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 5);
  const std::vector<float> before = theta;
  TrpoConfig config;
  config.fisher_subsample = 2;
  config.cg_damping = 1e-4;
  config.line_search_steps = 1;
  const TrpoStats rejected = trpo_update(policy, theta, b, config);
  EXPECT_FALSE(rejected.accepted);
  EXPECT_EQ(theta, before) << "a rejected step must leave θ untouched";

  config.line_search_steps = 60;  // backtracking far enough finds an acceptable step
  const TrpoStats accepted = trpo_update(policy, theta, b, config);
  ASSERT_TRUE(accepted.accepted);
  EXPECT_LT(accepted.step_fraction, 1.0);
  EXPECT_LE(accepted.kl, config.max_kl);
}

TEST(Trpo, EveryKthSequenceRepacksColumns) {
  const PolicyBatch b = make_batch(6);
  const PolicyBatch sub = every_kth_sequence(b, 2);
  ASSERT_EQ(sub.batch, 1);
  for (int t = 0; t < b.steps; ++t) EXPECT_EQ(sub.observations.col(t), b.observations.col(t * 2));
}

// Steady state: the first update sizes the workspace; the next, on a batch of the same shape,
// allocates nothing — its gradient, every Fisher-vector product of CG, every line-search trial.
TEST(Trpo, UpdateWithAWorkspaceAllocatesNothing) {
  const GaussianPolicy<float> policy(thesis_policy(11, 4));
  std::vector<float> theta(policy.parameter_count());
  policy.initialize(theta, 1);
  const PolicyBatch b = random_batch(11, 4, 100, 8, 2, true);  // a rollout's shape: 8 envs, 100 steps
  for (int subsample : {1, 3}) {
    TrpoConfig config;
    config.fisher_subsample = subsample;
    config.max_kl = 0.05;  // a long first step, so the line search backtracks
    TrpoWorkspace workspace;
    trpo_update(policy, theta, b, config, nullptr, workspace);
    TrpoStats stats;
    EXPECT_EQ(quadcrl::testing::allocations_during([&] { stats = trpo_update(policy, theta, b, config, nullptr, workspace); }), 0)
        << "Fisher subsample " << subsample;
    EXPECT_EQ(stats.fisher_products, config.cg_iterations);
    EXPECT_TRUE(stats.accepted);
  }
}

TEST(TrpoConfig, RejectsNonsense) {
  TrpoConfig c;
  c.max_kl = 0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = {};
  c.cg_iterations = 0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::policy
