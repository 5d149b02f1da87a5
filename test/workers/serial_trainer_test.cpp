// Short, honest learning runs: serial TRPO must beat a random policy by far on cart-pole and
// on MuJoCo's inverted pendulum within a small budget (a random policy balances ≈ 20 and
// ≈ 5 steps). The full runs are in scripts/bench-learning. And an environment plugin trains.
#include "workers/serial_trainer.hpp"

#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "workers/evaluation.hpp"

namespace quadcrl::workers {
namespace {

double train_and_evaluate(policy::Trunk network, std::int64_t budget, const std::string& task = "cartpole") {
  TrainerConfig config;
  config.task = task;
  config.network = network;
  config.seed = 3;
  SerialTrainer trainer(config);
  while (trainer.counters().env_steps < budget) trainer.iterate();
  const auto outcomes = evaluate_episodes(trainer.checkpoint(), task, {}, 5, 100);
  double mean = 0;
  for (const auto& o : outcomes) mean += o.episode_return / outcomes.size();
  return mean;
}

TEST(SerialTrainerLearning, MlpBalancesTheCartPole) { EXPECT_GT(train_and_evaluate(policy::Trunk::kMlp, 60'000), 500.0); }

// A random policy keeps the pole up for ≈ 5 steps (return ≈ 5); 1,000 is the whole episode.
TEST(SerialTrainerLearning, MlpBalancesTheMujocoPendulum) {
  EXPECT_GT(train_and_evaluate(policy::Trunk::kMlp, 150'000, "mujoco:inverted-pendulum"), 500.0);
}

TEST(SerialTrainerLearning, LstmBeatsARandomPolicyByFar) {
  EXPECT_GT(train_and_evaluate(policy::Trunk::kLstm, 30'000), 150.0);
}

TEST(SerialTrainer, TrainsAnEnvironmentPlugin) {
  TrainerConfig config;
  config.task = "plugin:" + std::string(QUADCRL_BINARY_DIR) + "/examples/plugin/libquadcrl_point_mass.so";
  config.network = policy::Trunk::kMlp;
  config.batch_steps = 800;
  SerialTrainer trainer(config);
  for (int k = 0; k < 3; ++k) {
    const UpdateReport r = trainer.iterate();
    EXPECT_TRUE(std::isfinite(r.mean_return)) << "update " << k;
    EXPECT_LT(r.mean_return, 0.0);  // costs only
  }
  EXPECT_EQ(trainer.counters().updates, 3);
  EXPECT_GE(trainer.counters().env_steps, 3 * 800);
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
