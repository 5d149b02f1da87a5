// What a worker job leaves in its folder at the end: metrics.csv holds a row for every update
// the workers counted (none of the last ones lost when the workers exit between two drains),
// and a resumed job keeps a best.qcrl that scored better than its first new evaluation.
#include "workers/supervision/job_runner.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/csv_rows.hpp"
#include "test/daemon/process_helpers.hpp"

namespace quadcrl::workers {
namespace {

namespace fs = std::filesystem;

std::vector<pid_t> children() { return quadcrl::test::children_of(::getpid()); }

// Blocks until every child has exited, leaving them to be reaped by their owner (WNOWAIT).
void wait_until_children_exited() {
  for (pid_t pid : children()) {
    siginfo_t info{};
    ::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOWAIT);
  }
}

// The `updates` column of metrics.csv.
std::multiset<std::int64_t> logged_updates(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::multiset<std::int64_t> updates;
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string wall_s, env_steps, update;
    std::getline(row, wall_s, ',');
    std::getline(row, env_steps, ',');
    std::getline(row, update, ',');
    updates.insert(std::stoll(update));
  }
  return updates;
}

// Cart-pole updates of one episode each, cheap enough that two workers count well over a
// thousand of them (more than the runner drains in one round) within a second or two.
WorkerJobConfig tiny_updates_job(const std::string& name, std::int64_t max_steps) {
  WorkerJobConfig job;
  job.trainer.task = "cartpole";
  job.trainer.network = policy::Trunk::kMlp;
  job.trainer.batch_steps = 1;
  job.trainer.envs = 2;
  job.trainer.value_fit.max_iterations = 1;
  job.trainer.trpo.cg_iterations = 1;
  job.trainer.trpo.line_search_steps = 1;
  job.trainer.trpo.max_kl = 1e-6;  // the pole keeps falling within some 20 steps
  job.workers = 2;
  job.budget = {max_steps, 0.0, 1'000'000, 1, 0, 1};
  job.job_id = name + "-" + std::to_string(::getpid());
  return job;
}

// The runner is held inside its first drain until both workers have spent the budget and
// exited, so every later record is in the ring when the runner next looks — and the
// workers are gone by then. None may be lost.
TEST(WorkerJobOutputs, MetricsHoldEveryUpdateTheWorkersCounted) {
  const WorkerJobConfig job = tiny_updates_job("test-drain", 55'000);
  const auto dir = std::filesystem::temp_directory_path() / job.job_id;
  std::filesystem::remove_all(dir);
  RunSignals signals;
  bool held = false;
  const auto hold_first_drain = [&](const UpdateReport&) {
    if (held) return;
    held = true;
    wait_until_children_exited();
  };
  const RunResult r = run_worker_training(job, std::nullopt, dir, signals, hold_first_drain, [](const std::string&) {});
  ASSERT_GT(r.counters.updates, 1024) << "too few updates to outlast one drain (1,024 records)";
  ASSERT_LT(r.counters.updates, 4000) << "more updates than the metrics ring holds";
  std::multiset<std::int64_t> expected;
  for (std::int64_t u = 1; u <= r.counters.updates; ++u) expected.insert(u);
  const std::multiset<std::int64_t> logged = logged_updates(dir / "metrics.csv");
  EXPECT_EQ(logged.size(), expected.size()) << "metrics.csv rows against the updates counted";
  EXPECT_TRUE(logged == expected) << "metrics.csv does not hold the updates 1.." << r.counters.updates << " once each";
  std::filesystem::remove_all(dir);
}

std::string file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A one-worker job run once into a fresh folder, then resumed from its checkpoint for 500
// more steps with an evaluation every update.
class ResumedJob {
 public:
  explicit ResumedJob(const std::string& id) : job_(tiny_updates_job(id, 2'000)), dir_(fs::temp_directory_path() / id) {
    job_.workers = 1;
    fs::remove_all(dir_);
    checkpoint_ = policy::load_checkpoint(run_worker_training(job_, std::nullopt, dir_, signals_, nullptr, quiet).checkpoint);
  }
  ~ResumedJob() { fs::remove_all(dir_); }
  const fs::path& dir() const { return dir_; }
  const policy::Checkpoint& checkpoint() const { return checkpoint_; }
  RunResult resume() {
    job_.budget.max_steps = checkpoint_.counters.env_steps + 500;
    job_.budget.eval_every = 1;
    return run_worker_training(job_, checkpoint_, dir_, signals_, nullptr, quiet);
  }

 private:
  static void quiet(const std::string&) {}
  WorkerJobConfig job_;
  fs::path dir_;
  RunSignals signals_;
  policy::Checkpoint checkpoint_;
};

// A best.qcrl that scored far above anything cart-pole can return (1,000 at most), with its
// row in eval.csv: the resumed job's evaluations all score lower and must leave it alone.
TEST(WorkerJobOutputs, AResumedJobKeepsABetterBest) {
  ResumedJob run("test-best");
  const policy::TrainingCounters& c = run.checkpoint().counters;
  fs::copy_file(run.dir() / "checkpoint.qcrl", run.dir() / "best.qcrl");
  std::ofstream(run.dir() / "eval.csv") << kEvalHeader << "\n0.1," << c.env_steps << "," << c.updates
                                        << ",1e+06,1e+06,40,1e+06\n";
  const std::string best_before = file_bytes(run.dir() / "best.qcrl");
  const RunResult resumed = run.resume();
  ASSERT_GE(quadcrl::testing::csv_rows(run.dir() / "eval.csv"), 2) << "the resumed job did not evaluate";
  EXPECT_TRUE(file_bytes(run.dir() / "best.qcrl") == best_before) << "a worse evaluation replaced best.qcrl";
  EXPECT_EQ(resumed.best_eval_return, 1e6);
}

// A job resumed from a checkpoint older than its best.qcrl (eval.csv's later rows dropped)
// keeps the best and its score.
TEST(WorkerJobOutputs, AJobResumedBehindItsBestKeepsIt) {
  ResumedJob run("test-behind-best");
  policy::Checkpoint later = run.checkpoint();  // a best evaluated after the checkpoint resumed from
  later.counters.updates += 3;
  EvalLog(run.dir(), 1).record(later, {1e6, 1e6, 40, 1e6});
  const std::string best_before = file_bytes(run.dir() / "best.qcrl");
  trim_logs_to(run.dir(), run.checkpoint().counters.updates);
  EXPECT_EQ(quadcrl::testing::csv_rows(run.dir() / "eval.csv"), 0) << "the row past the checkpoint stayed";
  const RunResult resumed = run.resume();
  ASSERT_GE(quadcrl::testing::csv_rows(run.dir() / "eval.csv"), 1) << "the resumed job did not evaluate";
  EXPECT_TRUE(file_bytes(run.dir() / "best.qcrl") == best_before) << "a worse evaluation replaced best.qcrl";
  EXPECT_EQ(resumed.best_eval_return, 1e6);
}

}  // namespace
}  // namespace quadcrl::workers
