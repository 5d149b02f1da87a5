// Jobs under mpirun, end to end through `quadcrl train` on this machine (TCP on loopback):
//   - 2 ranks × 2 sync workers train as 4 sync workers on one host do (the job's worker r·N + k
//     of H·N has the seed and batch share of worker r·N + k of one host; only the order of the
//     sums differs);
//   - a rank killed at a crash point ends the whole job with mpirun's report of it, and the
//     job resumes from rank 0's last checkpoint at the update after it, on 2 ranks or on one
//     host;
//   - short, honest asynchronous runs over 2 ranks learn the cart-pole and MuJoCo's inverted
//     pendulum (budgets as test/workers/supervision/job_runner_test.cpp's and serial_trainer_test.cpp's).
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim/mujoco/mujoco_task.hpp"

#include "policy/checkpoint.hpp"
#include "test/workers/mpi/mpirun.hpp"
#include "workers/training/training_run.hpp"

namespace quadcrl::test {
namespace {

namespace fs = std::filesystem;

const std::string kQuadcrl = std::string(QUADCRL_BINARY_DIR) + "/bin/quadcrl";

// `quadcrl train` of a small cart-pole job into `out`, then `extra`.
std::vector<std::string> train(const std::string& mode, int workers, const fs::path& out, const std::vector<std::string>& extra) {
  std::vector<std::string> args = {kQuadcrl, "train",     "--task", "cartpole",  "--policy",
                                   "mlp",    "--mode",    mode,     "--workers", std::to_string(workers),
                                   "--out",  out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

// `-np ranks` and the program's arguments.
std::vector<std::string> on_ranks(int ranks, std::vector<std::string> program) {
  program.insert(program.begin(), {"-np", std::to_string(ranks)});
  return program;
}

// The values of column `name` of a CSV file.
std::vector<double> csv_column(const fs::path& path, const std::string& name) {
  std::ifstream csv(path);
  std::string line, cell;
  std::getline(csv, line);
  std::stringstream header(line);
  int column = 0;
  while (std::getline(header, cell, ',') && cell != name) ++column;
  std::vector<double> values;
  while (std::getline(csv, line)) {
    std::stringstream row(line);
    for (int k = 0; k <= column; ++k) std::getline(row, cell, ',');
    values.push_back(std::stod(cell));
  }
  return values;
}

float max_abs_difference(const std::vector<float>& a, const std::vector<float>& b) {
  float m = 0;
  for (std::size_t k = 0; k < a.size(); ++k) m = std::max(m, std::abs(a[k] - b[k]));
  return m;
}

TEST(MpiTraining, TwoRanksOfTwoSyncWorkersTrainAsFourWorkersOnOneHost) {
  const fs::path dir = made_dir("mpi_sync_job");
  const std::vector<std::string> budget = {"--batch-steps", "1000", "--max-steps", "3000"};
  const MpirunOutcome ranks = run_mpirun(on_ranks(2, train("sync", 2, dir / "ranks", budget)), dir / "ranks.log", 60.0);
  ASSERT_TRUE(ranks.ended && ranks.exit_code == 0) << ranks.log;
  Process host;
  host.start(train("sync", 4, dir / "host", budget), dir / "host.log");
  ASSERT_EQ(host.wait(), 0) << file_text(dir / "host.log");
  const policy::Checkpoint a = policy::load_checkpoint(dir / "ranks" / "checkpoint.qcrl");
  const policy::Checkpoint b = policy::load_checkpoint(dir / "host" / "checkpoint.qcrl");
  EXPECT_EQ(a.counters.env_steps, b.counters.env_steps);
  EXPECT_EQ(a.counters.updates, b.counters.updates);
  EXPECT_EQ(a.counters.episodes, b.counters.episodes);
  std::vector<float> theta0(b.theta.size());
  policy::GaussianPolicy<float>(b.policy).initialize(theta0, 1);  // the job's seed
  const float step = max_abs_difference(b.theta, theta0);
  ASSERT_GT(step, 1e-3f);
  EXPECT_LT(max_abs_difference(a.theta, b.theta), 1e-3f * step);
  EXPECT_EQ(csv_column(dir / "ranks" / "metrics.csv", "updates"), csv_column(dir / "host" / "metrics.csv", "updates"));
  fs::remove_all(dir);
}

// Rank 1 of a sync job dies (SIGKILL) on its 300th exchange with rank 0 (in its 8th update).
// mpirun then ends rank 0 and reports the dead rank; the segments the SIGKILLs left are removed here.
TEST(MpiTraining, AKilledRankEndsTheJobAndItResumesFromItsCheckpoint) {
  const fs::path dir = made_dir("mpi_killed_rank");
  const std::vector<std::string> job =
      train("sync", 1, dir / "job", {"--batch-steps", "1000", "--max-steps", "100000000", "--checkpoint-every", "1"});
  std::vector<std::string> args = on_ranks(1, job);
  args.insert(args.end(), {":", "-np", "1", "/usr/bin/env", "QUADCRL_CRASH_AT=mpi-exchange:300"});
  args.insert(args.end(), job.begin(), job.end());
  const std::set<std::string> segments = train_segments();
  const MpirunOutcome killed = run_mpirun(args, dir / "killed.log", 30.0);
  remove_segments_left_since(segments);
  ASSERT_TRUE(killed.ended) << "the job hung after its rank died\n" << killed.log;
  EXPECT_NE(killed.exit_code, 0) << killed.log;
  EXPECT_NE(killed.log.find("rank 1"), std::string::npos) << killed.log;
  EXPECT_NE(killed.log.find("signal 9"), std::string::npos) << killed.log;
  const policy::Checkpoint saved = policy::load_checkpoint(dir / "job" / "checkpoint.qcrl");
  ASSERT_GE(saved.counters.updates, 1) << killed.log;

  const std::vector<std::string> resume = {"--batch-steps", "1000",
                                           "--max-steps",   std::to_string(saved.counters.env_steps + 2000),
                                           "--resume",      (dir / "job" / "checkpoint.qcrl").string()};
  const MpirunOutcome resumed = run_mpirun(on_ranks(2, train("sync", 1, dir / "resumed", resume)), dir / "resumed.log", 60.0);
  ASSERT_TRUE(resumed.ended && resumed.exit_code == 0) << resumed.log;
  // And on one host with the same 2 workers: the checkpoint does not depend on the rank count.
  Process one_host;
  one_host.start(train("sync", 2, dir / "one-host", resume), dir / "one-host.log");
  ASSERT_EQ(one_host.wait(), 0) << file_text(dir / "one-host.log");
  for (const char* run : {"resumed", "one-host"}) {
    const std::vector<double> updates = csv_column(dir / run / "metrics.csv", "updates");
    ASSERT_FALSE(updates.empty()) << run;
    EXPECT_EQ(updates.front(), static_cast<double>(saved.counters.updates + 1)) << run;
  }
  fs::remove_all(dir);
}

// The best evaluation of an asynchronous job of one worker on each of 2 ranks.
double best_async_evaluation(const std::string& name, const std::string& task, std::int64_t budget) {
  const fs::path dir = made_dir(name);
  std::vector<std::string> job =
      train("async", 1, dir / "job",
            {"--batch-steps", "2000", "--max-steps", std::to_string(budget), "--eval-every", "2", "--eval-episodes", "5"});
  job[3] = task;
  const MpirunOutcome run = run_mpirun(on_ranks(2, job), dir / "run.log", 300.0);
  EXPECT_TRUE(run.ended && run.exit_code == 0) << run.log;
  // One job: rank 1 exchanged with rank 0 (its summary), not a job of its own beside it.
  EXPECT_NE(run.log.find("MPI, rank 0: "), std::string::npos) << run.log;
  EXPECT_EQ(run.log.find("MPI, rank 0: 0 exchanges"), std::string::npos) << run.log;
  EXPECT_GE(policy::load_checkpoint(dir / "job" / "checkpoint.qcrl").counters.env_steps, budget);
  const std::vector<double> returns = csv_column(dir / "job" / "eval.csv", "eval_mean_return");
  fs::remove_all(dir);
  return returns.empty() ? 0.0 : *std::max_element(returns.begin(), returns.end());
}

TEST(MpiAsyncTrainingLearning, TwoRanksBalanceTheCartPole) {
  EXPECT_GT(best_async_evaluation("mpi_async_cartpole", "cartpole", 80'000), 500.0);
}

// A random policy keeps the pole up for ≈ 5 steps (return ≈ 5); 1,000 is the whole episode.
TEST(MpiAsyncTrainingLearning, TwoRanksBalanceTheMujocoPendulum) {
  if (!sim::mujoco_built()) GTEST_SKIP() << "built without MuJoCo (QUADCRL_MUJOCO=OFF)";
  EXPECT_GT(best_async_evaluation("mpi_async_pendulum", "mujoco:inverted-pendulum", 150'000), 500.0);
}

}  // namespace
}  // namespace quadcrl::test
