// Short, honest learning runs: serial TRPO must beat a random policy by far on cart-pole
// within a small budget (a random policy balances ≈ 20 steps). The full runs are in
// scripts/bench-learning.
#include "workers/serial_trainer.hpp"

#include <gtest/gtest.h>

#include "workers/evaluation.hpp"

namespace quadcrl::workers {
namespace {

double train_and_evaluate(policy::Trunk network, std::int64_t budget) {
  TrainerConfig config;
  config.task = "cartpole";
  config.network = network;
  config.seed = 3;
  SerialTrainer trainer(config);
  while (trainer.counters().env_steps < budget) trainer.iterate();
  const auto outcomes = evaluate_episodes(trainer.checkpoint(), "cartpole", {}, 5, 100);
  double mean = 0;
  for (const auto& o : outcomes) mean += o.episode_return / outcomes.size();
  return mean;
}

TEST(SerialTrainerLearning, MlpBalancesTheCartPole) { EXPECT_GT(train_and_evaluate(policy::Trunk::kMlp, 60'000), 500.0); }

TEST(SerialTrainerLearning, LstmBeatsARandomPolicyByFar) {
  EXPECT_GT(train_and_evaluate(policy::Trunk::kLstm, 30'000), 150.0);
}

TEST(SerialTrainer, ResumesExactlyFromItsCheckpoint) {
  TrainerConfig config;
  config.task = "cartpole";
  config.network = policy::Trunk::kMlp;
  config.batch_steps = 1000;
  SerialTrainer trainer(config);
  trainer.iterate();
  const policy::Checkpoint saved = trainer.checkpoint();
  SerialTrainer resumed(config, saved);
  EXPECT_EQ(resumed.checkpoint().theta, saved.theta);
  EXPECT_EQ(resumed.counters(), saved.counters);
  config.task = "hover";
  EXPECT_THROW(SerialTrainer(config, saved), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::workers
