// The job runner's workers killed at their crash points (faults/crash_point.hpp): a sync
// leader half-way through publishing the group's state, an async worker between adding its
// Δθ/Δφ and counting its update. Each job runs in a fresh process (test/shm/fresh_process.hpp)
// whose workers inherit QUADCRL_CRASH_AT; the first worker to get there dies
// (QUADCRL_CRASH_ONCE) and its replacement goes on. Promised: the job is respawned and
// finishes its budget, checkpoints keep coming, no update is counted twice.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "shm/parameter_store.hpp"
#include "test/shm/fresh_process.hpp"
#include "workers/concurrent/shared_state.hpp"
#include "workers/supervision/job_runner.hpp"

namespace quadcrl::workers {
namespace {

using quadcrl::testing::Failures;

// Ten updates of 400 steps on the cart-pole, 200 per worker, a checkpoint after every one.
WorkerJobConfig short_job(WorkerMode mode, const std::string& name) {
  WorkerJobConfig job;
  job.mode = mode;
  job.trainer.task = "cartpole";
  job.trainer.network = policy::Trunk::kMlp;
  job.trainer.batch_steps = 400;
  job.trainer.envs = 4;
  job.workers = 2;
  job.budget.max_steps = 4000;
  job.budget.checkpoint_every = 1;
  job.job_id = name + "-" + std::to_string(::getpid());
  return job;
}

struct CrashedRun {
  bool crashed = false;  // a worker died at the crash point
  std::vector<std::string> log;
  std::vector<std::int64_t> checkpointed;  // the updates of checkpoint.qcrl as the run went on
  std::vector<UpdateReport> reports;       // every update drained from the metrics ring
  std::optional<RunResult> result;
  std::string error;  // what the run threw
};

CrashedRun run_crashing_at(const WorkerJobConfig& job, const std::string& at, const std::filesystem::path& dir) {
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::filesystem::path once = dir / "crashed";
  ::setenv("QUADCRL_CRASH_AT", at.c_str(), 1);  // before the workers are forked
  ::setenv("QUADCRL_CRASH_ONCE", once.c_str(), 1);
  CrashedRun run;
  const auto on_update = [&](const UpdateReport& report) {
    run.reports.push_back(report);
    if (std::filesystem::exists(dir / "checkpoint.qcrl"))
      run.checkpointed.push_back(policy::load_checkpoint(dir / "checkpoint.qcrl").counters.updates);
  };
  RunSignals signals;
  try {
    run.result = run_worker_training(job, std::nullopt, dir, signals, on_update,
                                     [&](const std::string& line) { run.log.push_back(line); });
  } catch (const std::exception& e) {
    run.error = e.what();
  }
  run.crashed = std::filesystem::exists(once);
  return run;
}

std::vector<std::string> lines_with(const std::vector<std::string>& log, const std::string& text) {
  std::vector<std::string> found;
  std::copy_if(log.begin(), log.end(), std::back_inserter(found),
               [&](const std::string& l) { return l.find(text) != std::string::npos; });
  return found;
}

// What every crashed run must show: the worker died, was respawned, and the job spent its budget.
void expect_recovered(Failures& failures, const CrashedRun& run, const WorkerJobConfig& job) {
  failures.expect(run.crashed, "no worker died at the crash point");
  failures.expect(run.error.empty(), "the job failed: " + run.error);
  failures.expect(!lines_with(run.log, "respawning").empty(), "the dead worker was not respawned");
  const std::int64_t steps = run.result ? run.result->counters.env_steps : 0;
  failures.expect(steps >= job.budget.max_steps,
                  "the job ended at " + std::to_string(steps) + " of its " + std::to_string(job.budget.max_steps) + " env steps");
}

// The log after the first line containing `text`.
std::vector<std::string> log_after(const std::vector<std::string>& log, const std::string& text) {
  const auto it = std::find_if(log.begin(), log.end(), [&](const std::string& l) { return l.find(text) != std::string::npos; });
  return {it == log.end() ? it : it + 1, log.end()};
}

// The leader killed between the two sequence stores of its third
// publish (the one that starts update 3) left the sequence odd, and every later checkpoint
// was skipped. The respawned group's next publish must repair it. (A checkpoint due before
// the respawn may be skipped: the state is half published then, and is republished.)
std::string a_sync_leader_killed_mid_publish() {
  const WorkerJobConfig job = short_job(WorkerMode::kSync, "test-crash-publish");
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  const CrashedRun run = run_crashing_at(job, "sync-publish:3", dir);
  std::filesystem::remove_all(dir);
  Failures failures;
  expect_recovered(failures, run, job);
  const std::vector<std::string> skipped = lines_with(log_after(run.log, "respawning"), "skipped a checkpoint");
  failures.expect(skipped.empty(), std::to_string(skipped.size()) + " checkpoints were skipped after the respawn, the first: " +
                                       (skipped.empty() ? "" : skipped.front()));
  const std::int64_t last = run.checkpointed.empty() ? 0 : run.checkpointed.back();
  failures.expect(last > 3,
                  "no checkpoint after the crash round (the last during the run holds update " + std::to_string(last) + ")");
  return failures.text();
}

TEST(CrashRecovery, ASyncLeaderKilledMidPublishKeepsTheCheckpointsComing) {
  quadcrl::testing::expect_in_fresh_process(a_sync_leader_killed_mid_publish);
}

// An async worker killed after its Δθ/Δφ landed but before it counted the update: that
// update's steps and count are lost with it, none is counted twice, and the job ends.
std::string an_async_worker_killed_between_add_and_count() {
  const WorkerJobConfig job = short_job(WorkerMode::kAsync, "test-crash-add");
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  const CrashedRun run = run_crashing_at(job, "parameter-add:2", dir);
  std::filesystem::remove_all(dir);
  Failures failures;
  expect_recovered(failures, run, job);
  if (!run.result) return failures.text();
  const policy::TrainingCounters& counted = run.result->counters;
  std::set<std::int64_t> numbers;
  std::int64_t steps = 0;
  for (const UpdateReport& r : run.reports) {
    failures.expect(numbers.insert(r.counters.updates).second,
                    "update " + std::to_string(r.counters.updates) + " was counted twice");
    steps += r.batch_steps;
  }
  failures.expect(numbers.empty() || *numbers.rbegin() <= counted.updates, "an update numbered beyond the job's count");
  // The dead worker's batch is in no count: the steps of the updates reported add up to at
  // most the job's.
  failures.expect(steps <= counted.env_steps,
                  std::to_string(steps) + " steps reported, " + std::to_string(counted.env_steps) + " counted");
  return failures.text();
}

TEST(CrashRecovery, AnAsyncWorkerKilledBetweenItsAddAndItsCountIsNotCountedTwice) {
  quadcrl::testing::expect_in_fresh_process(an_async_worker_killed_between_add_and_count);
}

// The reader's side of the repair: while a dead leader's publish is open no copy is
// consistent, and the next publish makes one so again.
TEST(SharedState, ASnapshotAfterADeadPublisherWaitsOnlyForTheNextPublish) {
  const std::string id = "test-snapshot-" + std::to_string(::getpid());
  shm::ParameterStore store = shm::ParameterStore::create(id, {4, 2, 1, 16, 3, 0});
  policy::Checkpoint base;
  base.theta.assign(4, 1.0f);
  base.phi.assign(2, 2.0f);
  base.normalizer = policy::ObservationNormalizer(3);
  write_state(store, base);
  ASSERT_TRUE(snapshot_state(store, base, 0.0));
  shm::begin_publish(store.sync_control());  // a leader that died before ending it
  EXPECT_FALSE(snapshot_state(store, base, 0.0));
  const std::uint64_t begun = shm::begin_publish(store.sync_control());
  store.write_theta(std::vector<float>(4, 3.0f));
  shm::end_publish(store.sync_control(), begun);
  const std::optional<policy::Checkpoint> copy = snapshot_state(store, base, 0.0);
  ASSERT_TRUE(copy);
  EXPECT_EQ(copy->theta, std::vector<float>(4, 3.0f));
}

}  // namespace
}  // namespace quadcrl::workers
