// A short, honest asynchronous run: two forked workers sharing θ HOGWILD-style must balance
// the cart-pole far better than a random policy (≈ 20 steps) within a small budget. And a
// sync job resumed from its checkpoint ends exactly where an uninterrupted one ends.
#include "workers/job_runner.hpp"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "test/policy/same_training_state.hpp"

namespace quadcrl::workers {
namespace {

TEST(AsyncTrainingLearning, TwoWorkersBalanceTheCartPole) {
  WorkerJobConfig job;
  job.trainer.task = "cartpole";
  job.trainer.network = policy::Trunk::kMlp;
  job.trainer.batch_steps = 2000;
  job.workers = 2;
  job.budget = {80'000, 0.0, 10, 1, 2, 5};
  job.job_id = "test-async-" + std::to_string(::getpid());
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  RunSignals signals;
  std::vector<std::string> log;
  const RunResult r = run_worker_training(job, std::nullopt, dir, signals, nullptr, [&](const std::string& line) { log.push_back(line); });
  EXPECT_GE(r.counters.env_steps, 80'000);
  EXPECT_GT(r.best_eval_return, 500.0);
  EXPECT_TRUE(log.empty()) << log.front();
  EXPECT_FALSE(std::filesystem::exists("/dev/shm/quadcrl." + job.job_id));
  std::filesystem::remove_all(dir);
}

// The final checkpoint of `job` run to `max_steps`, from `resume` or afresh.
policy::Checkpoint train_to(WorkerJobConfig job, std::int64_t max_steps, std::optional<policy::Checkpoint> resume) {
  job.budget.max_steps = max_steps;
  job.job_id = "test-resume-" + std::to_string(::getpid());
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  RunSignals signals;
  const RunResult r = run_worker_training(job, std::move(resume), dir, signals, nullptr, [](const std::string&) {});
  policy::Checkpoint last = policy::load_checkpoint(r.checkpoint);
  std::filesystem::remove_all(dir);
  return last;
}

// A sync group is deterministic (its sums are taken in worker order) and its workers number
// their batches by the job's update counter, so stopping at a budget and resuming from the
// checkpoint changes nothing, bit for bit.
TEST(SyncTraining, ResumesExactlyFromItsCheckpoint) {
  WorkerJobConfig job;
  job.mode = WorkerMode::kSync;
  job.trainer.task = "cartpole";
  job.trainer.network = policy::Trunk::kMlp;
  job.trainer.batch_steps = 400;
  job.trainer.envs = 4;
  const policy::Checkpoint straight = train_to(job, 1600, std::nullopt);
  const policy::Checkpoint interrupted = train_to(job, 600, std::nullopt);
  ASSERT_GT(interrupted.counters.updates, 0);
  ASSERT_LT(interrupted.counters.updates, straight.counters.updates);
  const policy::Checkpoint resumed = train_to(job, 1600, interrupted);
  test::expect_same_training_state(resumed, straight);
}

}  // namespace
}  // namespace quadcrl::workers
