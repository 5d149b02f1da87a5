// The trainer configuration a job spec becomes: the reacher trains with trpo_mpi's γ, λ and
// λ-return value targets (its sample efficiency, docs/results.md), every other task with the
// trainer's defaults (the thesis's).
#include "workers/jobs/training_job.hpp"

#include <gtest/gtest.h>

namespace quadcrl::workers {
namespace {

JobSpec spec_for(const std::string& task) {
  JobSpec spec;
  spec.env.task = task;
  return spec;
}

TEST(TrainerConfigOfAJob, TheReacherDiscountsAndFitsItsValueAsTrpoMpi) {
  const TrainerConfig c = trainer_config(spec_for("mujoco:reacher"));
  EXPECT_EQ(c.gae.gamma, 0.99);
  EXPECT_EQ(c.gae.lambda, 0.98);
  EXPECT_TRUE(c.lambda_returns);
}

TEST(TrainerConfigOfAJob, OtherTasksKeepTheThesisSettings) {
  for (const char* task : {"hover", "cartpole", "mujoco:inverted-pendulum"}) {
    const TrainerConfig c = trainer_config(spec_for(task));
    EXPECT_EQ(c.gae.gamma, 0.995) << task;
    EXPECT_EQ(c.gae.lambda, 0.97) << task;
    EXPECT_FALSE(c.lambda_returns) << task;
  }
}

}  // namespace
}  // namespace quadcrl::workers
