// The trainer configuration a submitted job spec becomes: the reacher trains with trpo_mpi's
// batch, γ, λ and λ-return value targets (its sample efficiency, docs/results.md), the pole
// tasks with rewards scaled by 0.01, every other task with the trainer's defaults (the thesis's).
#include "workers/jobs/training_job.hpp"

#include <gtest/gtest.h>

namespace quadcrl::workers {
namespace {

JobSpec spec_for(const std::string& task) { return job_spec_from_json({{"task", task}}); }

TEST(TrainerConfigOfAJob, TheReacherDiscountsAndFitsItsValueAsTrpoMpi) {
  const TrainerConfig c = trainer_config(spec_for("mujoco:reacher"));
  EXPECT_EQ(c.gae.gamma, 0.99);
  EXPECT_EQ(c.gae.lambda, 0.98);
  EXPECT_TRUE(c.lambda_returns);
  EXPECT_EQ(c.batch_steps, 1024);
  EXPECT_EQ(c.value_fit.subsample, 1);  // its small batches: the value fit on all of them
}

// Their returns unscaled (−2,000 … 16,000) left pole-free unlearned in 3 M env steps.
TEST(TrainerConfigOfAJob, ThePoleTasksScaleTheirRewardsUnlessTheSpecSaysOtherwise) {
  for (const char* task : {"pole", "pole-free"}) {
    EXPECT_EQ(trainer_config(spec_for(task)).reward_scale, 0.01) << task;
    EXPECT_EQ(trainer_config(job_spec_from_json({{"task", task}, {"reward_scale", 1.0}})).reward_scale, 1.0) << task;
    EXPECT_EQ(trainer_config(spec_for(task)).gae.gamma, 0.995) << task;  // the rest stays the thesis's
  }
}

TEST(TrainerConfigOfAJob, OtherTasksKeepTheThesisSettings) {
  for (const char* task : {"hover", "cartpole", "mujoco:inverted-pendulum"}) {
    const TrainerConfig c = trainer_config(spec_for(task));
    EXPECT_EQ(c.gae.gamma, 0.995) << task;
    EXPECT_EQ(c.gae.lambda, 0.97) << task;
    EXPECT_FALSE(c.lambda_returns) << task;
    EXPECT_EQ(c.batch_steps, 5000) << task;
    EXPECT_EQ(c.value_fit.subsample, 0) << task;  // the value network's kind decides
    EXPECT_EQ(c.reward_scale, 1.0) << task;
  }
}

}  // namespace
}  // namespace quadcrl::workers
