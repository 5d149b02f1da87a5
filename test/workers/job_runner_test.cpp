// A short, honest asynchronous run: two forked workers sharing θ HOGWILD-style must balance
// the cart-pole far better than a random policy (≈ 20 steps) within a small budget. And each
// worker's random streams are its own and new at every start of the job.
#include "workers/job_runner.hpp"

#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "workers/worker_process.hpp"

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

// A job resumed at update 40 (or a worker respawned then) must not replay the streams its
// workers had at update 0; the split of the batch stays the same.
TEST(WorkerConfig, SeedsFollowTheWorkerAndTheJobsUpdateCounter) {
  TrainerConfig job;
  job.batch_steps = 1001;
  job.envs = 3;
  const TrainerConfig first = worker_config(job, 0, 2, 0);
  EXPECT_EQ(first.batch_steps, 501);
  EXPECT_EQ(first.envs, 2);
  EXPECT_EQ(worker_config(job, 0, 2, 0).seed, first.seed);
  EXPECT_NE(worker_config(job, 1, 2, 0).seed, first.seed);
  EXPECT_NE(worker_config(job, 0, 2, 40).seed, first.seed);
  job.seed = 2;
  EXPECT_NE(worker_config(job, 0, 2, 0).seed, first.seed);
}

}  // namespace
}  // namespace quadcrl::workers
