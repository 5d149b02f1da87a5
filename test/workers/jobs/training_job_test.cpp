// The trainer configuration a job spec becomes: the reacher trains with trpo_mpi's γ and λ
// (its sample efficiency, docs/results.md), every other task with the thesis's.
#include "workers/jobs/training_job.hpp"

#include <gtest/gtest.h>

namespace quadcrl::workers {
namespace {

JobSpec spec_for(const std::string& task) {
  JobSpec spec;
  spec.env.task = task;
  return spec;
}

TEST(TrainerConfigOfAJob, TheReacherDiscountsAsTrpoMpi) {
  const TrainerConfig c = trainer_config(spec_for("mujoco:reacher"));
  EXPECT_EQ(c.gae.gamma, 0.99);
  EXPECT_EQ(c.gae.lambda, 0.98);
}

TEST(TrainerConfigOfAJob, OtherTasksKeepTheThesisDiscount) {
  for (const char* task : {"hover", "cartpole", "mujoco:inverted-pendulum"}) {
    const TrainerConfig c = trainer_config(spec_for(task));
    EXPECT_EQ(c.gae.gamma, 0.995) << task;
    EXPECT_EQ(c.gae.lambda, 0.97) << task;
  }
}

}  // namespace
}  // namespace quadcrl::workers
