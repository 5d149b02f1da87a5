// Short, honest learning runs: serial TRPO must beat a random policy by far on cart-pole and
// on MuJoCo's inverted pendulum within a small budget (a random policy balances ≈ 20 and
// ≈ 5 steps). The full runs are in scripts/bench-learning. And an environment plugin trains,
// and a resumed run continues exactly as an uninterrupted one.
#include "workers/serial_trainer.hpp"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "test/policy/same_training_state.hpp"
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

// Five times a random policy's ≈ 20 steps (seed 3 reaches ≈ 149 at 30,000 steps).
TEST(SerialTrainerLearning, LstmBeatsARandomPolicyByFar) {
  EXPECT_GT(train_and_evaluate(policy::Trunk::kLstm, 30'000), 100.0);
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

TrainerConfig small_cartpole(policy::Trunk network, std::int64_t batch_steps) {
  TrainerConfig config;
  config.task = "cartpole";
  config.network = network;
  config.batch_steps = batch_steps;
  config.envs = 4;
  return config;
}

// Three updates straight equal one update, an interruption and two more, bit for bit: in
// memory and through the checkpoint file.
void expect_exact_resume(const TrainerConfig& config) {
  SerialTrainer straight(config);
  for (int k = 0; k < 3; ++k) straight.iterate();

  SerialTrainer interrupted(config);
  interrupted.iterate();
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("serial-resume-" + std::to_string(::getpid()) + ".qcrl");
  policy::save_checkpoint(file, interrupted.checkpoint(), 1);
  SerialTrainer in_memory(config, interrupted.checkpoint()), from_file(config, policy::load_checkpoint(file));
  std::filesystem::remove(file);
  for (SerialTrainer* resumed : {&in_memory, &from_file}) {
    for (int k = 0; k < 2; ++k) resumed->iterate();
    test::expect_same_training_state(resumed->checkpoint(), straight.checkpoint());
  }
}

TEST(SerialTrainer, ResumesExactlyFromItsCheckpoint) { expect_exact_resume(small_cartpole(policy::Trunk::kMlp, 1000)); }

TEST(SerialTrainer, ResumesTheLstmExactlyFromItsCheckpoint) {
  TrainerConfig config = small_cartpole(policy::Trunk::kLstm, 100);
  config.trpo.cg_iterations = 5;  // a fast update: every part of it still runs
  config.value_fit.max_iterations = 5;
  expect_exact_resume(config);
}

TEST(SerialTrainer, RefusesACheckpointOfAnotherTask) {
  TrainerConfig config = small_cartpole(policy::Trunk::kMlp, 200);
  const policy::Checkpoint saved = SerialTrainer(config).checkpoint();
  config.task = "hover";
  EXPECT_THROW(SerialTrainer(config, saved), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::workers
