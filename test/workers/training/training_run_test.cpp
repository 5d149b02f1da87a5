// EvalLog: every evaluation is a row of eval.csv, and best.qcrl is the policy of the best row
// whatever order the evaluations come in.
#include "workers/training/training_run.hpp"

#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "workers/evaluation/evaluation.hpp"
#include "workers/training/serial_trainer.hpp"

namespace quadcrl::workers {
namespace {

policy::Checkpoint cartpole_after(int updates) {
  TrainerConfig config;
  config.task = "cartpole";
  config.network = policy::Trunk::kMlp;
  config.batch_steps = 1000;
  SerialTrainer trainer(config);
  for (int k = 0; k < updates; ++k) trainer.iterate();
  return trainer.checkpoint();
}

double evaluated_return(const policy::Checkpoint& c, int episodes) {
  double mean = 0;
  for (const EpisodeOutcome& o : evaluate_episodes(c, "cartpole", {}, episodes, EvalLog::kFirstSeed))
    mean += o.episode_return / episodes;
  return mean;
}

TEST(EvalLog, BestPolicyIsTheBestRowInEitherOrder) {
  constexpr int kEpisodes = 3;
  const policy::Checkpoint better = cartpole_after(4), worse = cartpole_after(0);
  ASSERT_GT(evaluated_return(better, kEpisodes), evaluated_return(worse, kEpisodes));
  const auto dir = std::filesystem::temp_directory_path() / ("quadcrl_eval_log_" + std::to_string(::getpid()));
  for (const bool better_first : {true, false}) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    EvalLog log(dir, kEpisodes);
    log.evaluate(better_first ? better : worse, "cartpole", {});
    log.evaluate(better_first ? worse : better, "cartpole", {});
    EXPECT_EQ(log.best(), evaluated_return(better, kEpisodes));
    EXPECT_EQ(policy::load_checkpoint(dir / "best.qcrl").theta, better.theta) << "better first: " << better_first;
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace quadcrl::workers
