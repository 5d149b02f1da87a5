// A short, honest asynchronous run: two forked workers sharing θ HOGWILD-style must balance
// the cart-pole far better than a random policy (≈ 20 steps) within a small budget. A sync
// job resumed from its checkpoint ends exactly where an uninterrupted one ends. And the
// supervision does not wait for evaluations: a worker killed while a slow one runs is
// respawned at once, and a job that fails meanwhile abandons it. Workers that the job's own
// stop signal killed are not respawned.
#include "workers/supervision/job_runner.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "test/csv_rows.hpp"
#include "test/daemon/process_helpers.hpp"
#include "test/policy/same_training_state.hpp"

namespace quadcrl::workers {
namespace {

using Clock = std::chrono::steady_clock;

std::vector<pid_t> children() { return quadcrl::test::children_of(::getpid()); }

int eval_rows(const std::filesystem::path& dir) { return quadcrl::testing::csv_rows(dir / "eval.csv"); }

// Cart-pole with an evaluation due after every update, and so many evaluation episodes that
// one takes seconds: after one update the pole falls within some 100 steps, and 60,000 such
// episodes take ~2.5 s of CPU here.
WorkerJobConfig slow_evaluation_job(const std::string& name) {
  WorkerJobConfig job;
  job.trainer.task = "cartpole";
  job.trainer.network = policy::Trunk::kMlp;
  job.trainer.batch_steps = 500;
  job.workers = 2;
  job.budget = {1'000'000'000, 1.0, 1000, 1, 1, 60'000};
  job.job_id = name + "-" + std::to_string(::getpid());
  return job;
}

// Kills one worker at the first update: before the first evaluation starts (it is due right
// after this update is drained), so the worker's death is pending throughout it.
struct WorkerKiller {
  Clock::time_point killed{};
  void operator()(const UpdateReport&) {
    if (killed != Clock::time_point{}) return;
    const std::vector<pid_t> workers = children();
    ASSERT_EQ(workers.size(), 2u);
    ::kill(workers[0], SIGKILL);
    killed = Clock::now();
  }
};

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }

TEST(JobRunner, AWorkerKilledDuringASlowEvaluationIsRespawnedAtOnce) {
  const WorkerJobConfig job = slow_evaluation_job("test-slow-eval");
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  RunSignals signals;
  WorkerKiller killer;
  Clock::time_point respawned{};
  int rows_at_respawn = -1;
  const auto log = [&](const std::string& line) {
    if (line.find("respawning") == std::string::npos || respawned != Clock::time_point{}) return;
    respawned = Clock::now();
    rows_at_respawn = eval_rows(dir);
  };
  const RunResult r = run_worker_training(job, std::nullopt, dir, signals, std::ref(killer), log);
  const Clock::time_point ended = Clock::now();
  ASSERT_NE(killer.killed, Clock::time_point{});
  ASSERT_NE(respawned, Clock::time_point{}) << "the killed worker was not respawned";
  std::printf("respawned %.3f s after the kill; the run ended %.3f s after it\n", seconds(respawned - killer.killed),
              seconds(ended - killer.killed));
  // The run ends only once its last evaluation is recorded, long after the 1-s budget: the
  // time from the kill to the end is (at least) that of the evaluation.
  const double evaluation_s = seconds(ended - killer.killed);
  EXPECT_GT(evaluation_s, 0.5) << "the evaluation was too quick to prove anything";
  EXPECT_EQ(rows_at_respawn, 0) << "the respawn waited for the evaluation";
  EXPECT_LT(seconds(respawned - killer.killed), std::min(0.25 * evaluation_s, 1.0));
  EXPECT_GE(eval_rows(dir), 1);
  EXPECT_TRUE(std::filesystem::exists(dir / "best.qcrl"));
  EXPECT_GT(r.best_eval_return, 0.0);
  EXPECT_TRUE(children().empty());
  std::filesystem::remove_all(dir);
}

TEST(JobRunner, AJobThatFailsDuringAnEvaluationAbandonsItAtOnce) {
  WorkerJobConfig job = slow_evaluation_job("test-abandon-eval");
  job.max_respawns = 0;  // the killed worker fails the job
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  RunSignals signals;
  WorkerKiller killer;
  EXPECT_THROW(run_worker_training(job, std::nullopt, dir, signals, std::ref(killer), [](const std::string&) {}),
               std::runtime_error);
  EXPECT_LT(seconds(Clock::now() - killer.killed), 0.5);
  EXPECT_TRUE(children().empty()) << "a worker or the evaluation outlived the job";
  EXPECT_EQ(eval_rows(dir), 0);
  EXPECT_FALSE(std::filesystem::exists("/dev/shm/quadcrl." + job.job_id));
  std::filesystem::remove_all(dir);
}

// A signal that stops the job may reach its workers too (mpirun ends a rank's process group
// with SIGTERM): a worker it killed is part of the stop, not a crash to respawn. The stop is
// raised and the workers are dead (not yet reaped) before the runner's next reap, the
// window in which a runner that looks at its signals only after reaping respawned them.
TEST(JobRunner, WorkersKilledByTheJobsOwnStopSignalAreNotRespawned) {
  WorkerJobConfig job;
  job.trainer.task = "cartpole";
  job.trainer.network = policy::Trunk::kMlp;
  job.trainer.batch_steps = 500;
  job.budget = {1'000'000'000, 0.0, 1000, 1, 0, 1};
  job.job_id = "test-stop-signal-" + std::to_string(::getpid());
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  RunSignals signals;
  bool signalled = false;
  const auto stop_with_the_workers = [&](const UpdateReport&) {
    if (std::exchange(signalled, true)) return;
    signals.stop.store(true);
    for (const pid_t worker : children()) {
      ::kill(worker, SIGTERM);
      siginfo_t info{};
      ASSERT_EQ(::waitid(P_PID, static_cast<id_t>(worker), &info, WEXITED | WNOWAIT), 0);  // dead, left to reap
    }
  };
  std::vector<std::string> lines;
  const RunResult r = run_worker_training(job, std::nullopt, dir, signals, stop_with_the_workers,
                                          [&](const std::string& line) { lines.push_back(line); });
  ASSERT_TRUE(signalled);
  EXPECT_TRUE(r.stopped);
  for (const std::string& line : lines) EXPECT_EQ(line.find("respawning"), std::string::npos) << line;
  EXPECT_TRUE(children().empty());
  EXPECT_TRUE(std::filesystem::exists(dir / "checkpoint.qcrl"));
  std::filesystem::remove_all(dir);
}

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
  const RunResult r =
      run_worker_training(job, std::nullopt, dir, signals, nullptr, [&](const std::string& line) { log.push_back(line); });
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

// The hyperparameters reach forked workers: their networks' sizes and, with normalisation
// off, no worker merges statistics (a sync group's reduction and the async merge alike).
TEST(WorkerTraining, WorkersTrainWithTheJobsSizesAndWithoutNormalisation) {
  for (const WorkerMode mode : {WorkerMode::kSync, WorkerMode::kAsync}) {
    WorkerJobConfig job;
    job.mode = mode;
    job.workers = 2;
    job.trainer.task = "cartpole";
    job.trainer.network = policy::Trunk::kMlp;
    job.trainer.policy_sizes = {16, 8};
    job.trainer.value_network = policy::Trunk::kLstm;
    job.trainer.value_sizes = {8, 4};
    job.trainer.normalize_observations = false;
    job.trainer.batch_steps = 200;
    job.trainer.envs = 4;
    const policy::Checkpoint last = train_to(job, 600, std::nullopt);
    EXPECT_GT(last.counters.updates, 1);
    EXPECT_EQ(last.normalizer.count(), 0.0) << (mode == WorkerMode::kSync ? "sync" : "async");
    EXPECT_EQ(last.policy.hidden_size, 16);
    EXPECT_EQ(last.policy.trunk_size, 8);
    EXPECT_EQ(last.value, (policy::NetworkSpec{policy::Trunk::kLstm, 4, 8, 4, 1}));
  }
}

}  // namespace
}  // namespace quadcrl::workers
