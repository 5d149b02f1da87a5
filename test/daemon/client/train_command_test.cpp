// `quadcrl train`, `eval` and `fly --controller policy:` end to end with the real binary.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "policy/checkpoint.hpp"
#include "test/csv_rows.hpp"
#include "test/daemon/process_helpers.hpp"
#include "workers/training/training_run.hpp"

namespace {

using quadcrl::test::children_of;
using quadcrl::test::file_text;

const std::string kQuadcrl = std::string(QUADCRL_BINARY_DIR) + "/bin/quadcrl";

using quadcrl::test::fresh_dir;

std::string output_of(const std::string& args) {
  std::string out;
  FILE* pipe = ::popen((kQuadcrl + " " + args + " 2>/dev/null").c_str(), "r");
  char buffer[4096];
  while (const std::size_t n = std::fread(buffer, 1, sizeof buffer, pipe)) out.append(buffer, n);
  EXPECT_EQ(::pclose(pipe), 0) << args;
  return out;
}

// What the command wrote on stderr; its exit code goes to `code`.
std::string stderr_of(const std::string& args, int& code) {
  const std::string log = (fresh_dir("quadcrl_stderr").string() + ".txt");
  code = WEXITSTATUS(std::system((kQuadcrl + " " + args + " > /dev/null 2> " + log).c_str()));
  std::string text = file_text(log);
  std::filesystem::remove(log);
  return text;
}

TEST(TrainCommand, WritesMetricsAndACheckpointThatEvalAndFlyUse) {
  const auto dir = fresh_dir("quadcrl_train");
  output_of("train --task hover --policy mlp --batch-steps 2000 --max-steps 4000 --out " + dir.string());
  std::ifstream metrics(dir / "metrics.csv");
  std::string header, row;
  std::getline(metrics, header);
  EXPECT_EQ(header, "wall_s,env_steps,updates,mean_return,mean_episode_s,kl,entropy,value_loss,steps_per_s");
  int rows = 0;
  while (std::getline(metrics, row)) ++rows;
  EXPECT_GE(rows, 2);
  const auto checkpoint = (dir / "checkpoint.qcrl").string();
  EXPECT_EQ(quadcrl::policy::load_checkpoint(checkpoint).task, "hover");

  const auto eval =
      nlohmann::json::parse(output_of("eval --checkpoint " + checkpoint + " --task hover --episodes 2 --seconds 5 --json"));
  EXPECT_EQ(eval["episodes"], 2);
  EXPECT_TRUE(eval["mean"].contains("absement_x"));
  EXPECT_TRUE(eval["worst"].contains("survived_s"));
  const auto fly = nlohmann::json::parse(output_of("fly --controller policy:" + checkpoint + " --seconds 5 --json"));
  EXPECT_TRUE(fly.contains("absement_y"));

  // A policy for another task's sizes is refused with the reason.
  const int status = std::system((kQuadcrl + " fly --task pole --controller policy:" + checkpoint + " > /dev/null 2>&1").c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::filesystem::remove_all(dir);
}

TEST(TrainCommand, PeriodicEvaluationKeepsTheBestPolicy) {
  const auto dir = fresh_dir("quadcrl_train_eval");
  output_of("train --task cartpole --policy mlp --batch-steps 1000 --max-steps 5000 --eval-every 2 --eval-episodes 3 --out " +
            dir.string());
  std::ifstream evals(dir / "eval.csv");
  std::string header, row;
  std::getline(evals, header);
  EXPECT_EQ(header, "wall_s,env_steps,updates,eval_mean_return,eval_min_return,eval_mean_steps,eval_best_half_mean");
  double best = -1;
  std::int64_t best_updates = -1;
  while (std::getline(evals, row)) {
    std::vector<double> field;
    std::stringstream cells(row);
    for (std::string cell; std::getline(cells, cell, ',');) field.push_back(std::stod(cell));
    ASSERT_EQ(field.size(), 7u) << row;
    const double mean = field[3], lowest = field[4], best_half = field[6];
    const double printed = 1e-5 * std::max(1.0, std::abs(mean));  // both rounded to 6 digits in the file
    EXPECT_LE(lowest, mean + printed) << row;
    EXPECT_GE(best_half, mean - printed) << row;  // the better half's mean is never below the mean
    if (mean > best) best = mean, best_updates = static_cast<std::int64_t>(field[2]);
  }
  // best.qcrl is the policy of the best row: flying it on the evaluation's seeds gives that score.
  const auto best_policy = quadcrl::policy::load_checkpoint(dir / "best.qcrl");
  EXPECT_EQ(best_policy.task, "cartpole");
  EXPECT_EQ(best_policy.counters.updates, best_updates);
  const nlohmann::json again = nlohmann::json::parse(output_of("eval --checkpoint " + (dir / "best.qcrl").string() +
                                                               " --task cartpole --episodes 3 --json --seed " +
                                                               std::to_string(quadcrl::workers::EvalLog::kFirstSeed)));
  EXPECT_NEAR(again["mean_return"].get<double>(), best, 1e-5 * best);
  std::filesystem::remove_all(dir);
}

// The updates column of a CSV the training writes, in file order.
std::vector<int> updates_logged(const std::filesystem::path& csv) {
  std::ifstream in(csv);
  std::vector<int> updates;
  std::string line;
  std::getline(in, line);  // the header
  while (std::getline(in, line)) {
    std::stringstream cells(line);
    std::string cell;
    for (int k = 0; k < 3; ++k) std::getline(cells, cell, ',');
    updates.push_back(std::stoi(cell));
  }
  return updates;
}

// 1, 2, …, n.
std::vector<int> one_to(int n) {
  std::vector<int> updates(static_cast<std::size_t>(std::max(n, 0)));
  std::iota(updates.begin(), updates.end(), 1);
  return updates;
}

// Resumed from an older checkpoint (as a restarted job is, from its last), a run logs each
// update once: the rows past the checkpoint, which it logs again, are dropped first.
TEST(TrainCommand, ARunResumedFromAnOlderCheckpointLogsEachUpdateOnce) {
  const auto dir = fresh_dir("quadcrl_train_resume_logs");
  const std::string train =
      "train --task cartpole --policy mlp --batch-steps 500 --checkpoint-every 2 --keep-checkpoints 3 "
      "--eval-every 1 --eval-episodes 1 --out " +
      dir.string();
  output_of(train + " --max-steps 3000");
  const int first = static_cast<int>(updates_logged(dir / "metrics.csv").size());
  ASSERT_EQ(updates_logged(dir / "metrics.csv"), one_to(first));
  // The checkpoints of every other update and the final one: the oldest kept is behind the end.
  const auto older = dir / "checkpoint.2.qcrl";
  ASSERT_LT(quadcrl::policy::load_checkpoint(older).counters.updates, first);
  std::filesystem::copy_file(older, dir / "resume.qcrl");
  output_of(train + " --max-steps 6000 --resume " + (dir / "resume.qcrl").string());
  const int last = quadcrl::policy::load_checkpoint(dir / "checkpoint.qcrl").counters.updates;
  EXPECT_GT(last, first);
  EXPECT_EQ(updates_logged(dir / "metrics.csv"), one_to(last));
  EXPECT_EQ(updates_logged(dir / "eval.csv"), one_to(last));
  std::filesystem::remove_all(dir);
}

// Resuming an MLP's checkpoint with --policy lstm is refused before anything is trained or
// written (it once said "lstm policy" and trained the MLP); without --policy, the MLP resumes.
TEST(TrainCommand, AResumedPolicyOfAnotherKindIsRefused) {
  const auto dir = fresh_dir("quadcrl_train_resume_kind");
  const std::string train = "train --task cartpole --batch-steps 500 --out " + dir.string();
  output_of(train + " --policy mlp --max-steps 1000");
  const auto checkpoint = dir / "checkpoint.qcrl";
  std::filesystem::copy_file(checkpoint, dir / "resume.qcrl");
  const std::string resume = " --max-steps 2000 --resume " + (dir / "resume.qcrl").string();
  int code = 0;
  const std::string refused = stderr_of(train + " --policy lstm" + resume, code);
  EXPECT_EQ(code, 2) << refused;
  EXPECT_NE(refused.find("'lstm' differs from the resumed checkpoint's 'mlp'"), std::string::npos) << refused;
  EXPECT_EQ(file_text(checkpoint), file_text(dir / "resume.qcrl")) << "the refused run wrote a checkpoint";
  EXPECT_NE(stderr_of(train + resume, code).find("mlp policy"), std::string::npos);
  EXPECT_EQ(code, 0);
  std::filesystem::remove_all(dir);
}

TEST(TrainCommand, InterruptStopsCleanlyWithAFinalCheckpoint) {
  const auto dir = fresh_dir("quadcrl_train_sigint");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::freopen("/dev/null", "w", stdout);
    ::freopen("/dev/null", "w", stderr);
    ::execl(kQuadcrl.c_str(), "quadcrl", "train", "--task", "cartpole", "--policy", "mlp", "--max-steps", "100000000", "--out",
            dir.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait for the first metrics row, then interrupt.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream metrics(dir / "metrics.csv");
    std::string line;
    int lines = 0;
    while (std::getline(metrics, line)) ++lines;
    if (lines >= 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  const auto checkpoint = quadcrl::policy::load_checkpoint(dir / "checkpoint.qcrl");
  EXPECT_GE(checkpoint.counters.updates, 1);
  std::filesystem::remove_all(dir);
}

// Starts `quadcrl ARGS...` with stdout to /dev/null and stderr to `log`; returns its pid.
pid_t start_quadcrl(const std::vector<std::string>& args, const std::filesystem::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::freopen("/dev/null", "w", stdout);
    ::freopen(log.c_str(), "w", stderr);
    std::vector<char*> argv{const_cast<char*>("quadcrl")};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(kQuadcrl.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

int metrics_rows(const std::filesystem::path& dir) { return quadcrl::testing::csv_rows(dir / "metrics.csv"); }

bool wait_for_rows(const std::filesystem::path& dir, int rows) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (metrics_rows(dir) < rows)
    if (std::chrono::steady_clock::now() > deadline)
      return false;
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return true;
}

// Starts a cart-pole job of 2 workers in `mode` (async or sync) in `dir` and waits for its
// first 2 updates.
pid_t start_worker_job(const std::string& mode, const std::filesystem::path& dir, const std::string& max_steps) {
  std::filesystem::create_directories(dir);
  const pid_t runner = start_quadcrl({"train", "--task", "cartpole", "--policy", "mlp", "--mode", mode, "--workers", "2",
                                      "--batch-steps", "2000", "--max-steps", max_steps, "--out", dir.string()},
                                     dir / "log");
  EXPECT_TRUE(wait_for_rows(dir, 2)) << file_text(dir / "log");
  return runner;
}

class TrainCommandWorkers : public testing::TestWithParam<std::string> {};

TEST_P(TrainCommandWorkers, KilledWorkerIsRespawnedAndTheJobCompletes) {
  const auto dir = fresh_dir("quadcrl_kill_" + GetParam());
  const pid_t runner = start_worker_job(GetParam(), dir, "60000");
  std::vector<pid_t> workers = children_of(runner);
  ASSERT_EQ(workers.size(), 2u);
  std::sort(workers.begin(), workers.end());
  ASSERT_EQ(::kill(workers[0], SIGKILL), 0);  // worker 0: in sync mode, the leader
  int status = 0;
  ::waitpid(runner, &status, 0);
  const std::string log = file_text(dir / "log");
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 0) << log;
  EXPECT_NE(log.find("killed by signal 9; respawning (1 of 3 in the last"), std::string::npos) << log;
  const auto checkpoint = quadcrl::policy::load_checkpoint(dir / "checkpoint.qcrl");
  EXPECT_GE(checkpoint.counters.env_steps, 60000);
  for (float v : checkpoint.theta) ASSERT_TRUE(std::isfinite(v));
  EXPECT_FALSE(std::filesystem::exists("/dev/shm/quadcrl.train-" + std::to_string(runner)));
  std::filesystem::remove_all(dir);
}

TEST_P(TrainCommandWorkers, SigtermStopsWorkersCheckpointsAndRemovesTheSegment) {
  const auto dir = fresh_dir("quadcrl_term_" + GetParam());
  const pid_t runner = start_worker_job(GetParam(), dir, "100000000");
  const std::string segment = "/dev/shm/quadcrl.train-" + std::to_string(runner);
  EXPECT_TRUE(std::filesystem::exists(segment));
  const std::vector<pid_t> workers = children_of(runner);
  ::kill(runner, SIGTERM);
  int status = 0;
  ::waitpid(runner, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << file_text(dir / "log");
  EXPECT_FALSE(std::filesystem::exists(segment));
  for (pid_t w : workers) EXPECT_NE(::kill(w, 0), 0) << "worker " << w << " outlived the job";
  EXPECT_GE(quadcrl::policy::load_checkpoint(dir / "checkpoint.qcrl").counters.updates, 2);
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Modes, TrainCommandWorkers, testing::Values("async", "sync"),
                         [](const testing::TestParamInfo<std::string>& mode) { return mode.param; });

TEST(TrainCommand, BadOptionsAreRefused) {
  for (const char* args : {"train --task hoover", "train --mode hogwild", "train --mode async --workers 0", "train --policy gru",
                           "train --batch-steps 0", "eval --checkpoint /nonexistent.qcrl --task hover"}) {
    const int status = std::system((kQuadcrl + " " + args + " > /dev/null 2>&1").c_str());
    EXPECT_NE(WEXITSTATUS(status), 0) << args;
  }
}

// `--spec FILE`: the job as quadcrld takes it, read as strictly (what an mpirun rank runs).

TEST(TrainCommand, SpecFileRunsTheJobItHoldsAndWritesTheResult) {
  const auto dir = fresh_dir("quadcrl_spec");
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "spec.json")
      << R"({"task": "cartpole", "policy": "mlp", "batch_steps": 1000, "max_steps": 3000, "seed": 7})";
  output_of("train --spec " + (dir / "spec.json").string() + " --out " + (dir / "out").string() + " --result " +
            (dir / "result.json").string());
  const nlohmann::json result = nlohmann::json::parse(file_text(dir / "result.json"));
  EXPECT_FALSE(result["stopped"]);
  EXPECT_GE(result["env_steps"], 3000);
  EXPECT_EQ(quadcrl::policy::load_checkpoint(dir / "out" / "checkpoint.qcrl").task, "cartpole");

  int code = 0;
  EXPECT_NE(stderr_of("train --spec " + (dir / "spec.json").string() + " --max-steps 10", code).find("--max-steps"),
            std::string::npos);
  EXPECT_EQ(code, 2);
  std::ofstream(dir / "bad.json") << R"({"task": "cartpole", "max_stepz": 10})";
  EXPECT_NE(stderr_of("train --spec " + (dir / "bad.json").string(), code).find("max_stepz: unknown field"), std::string::npos);
  EXPECT_EQ(code, 2);
  std::ofstream(dir / "torn.json") << R"({"task": "cartp)";
  EXPECT_NE(stderr_of("train --spec " + (dir / "torn.json").string(), code).find("is not JSON"), std::string::npos);
  EXPECT_EQ(code, 2);
  EXPECT_NE(stderr_of("train --spec " + (dir / "missing.json").string(), code).find("cannot read"), std::string::npos);
  EXPECT_EQ(code, 2);
  std::filesystem::remove_all(dir);
}

// A runner or an MPI rank killed with SIGKILL leaves its segment: the next train removes the
// segments of trains that are gone, and only those.
TEST(TrainCommand, RemovesTheSegmentsOfTrainsThatAreGone) {
  const pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  ::waitpid(dead, nullptr, 0);
  const std::filesystem::path left = "/dev/shm/quadcrl.train-" + std::to_string(dead);
  const std::filesystem::path live = "/dev/shm/quadcrl.train-" + std::to_string(::getpid());
  std::ofstream(left) << "left by a killed train";
  std::ofstream(live) << "a running train's";
  const auto dir = fresh_dir("quadcrl_sweep");
  int code = 0;
  const std::string log = stderr_of(
      "train --task cartpole --policy mlp --mode sync --workers 1 --batch-steps 1000 --max-steps 1000 --out " + dir.string(),
      code);
  EXPECT_EQ(code, 0) << log;
  EXPECT_FALSE(std::filesystem::exists(left)) << log;
  EXPECT_NE(log.find("removed " + left.string() + ", left by process " + std::to_string(dead) + ", which is gone"),
            std::string::npos)
      << log;
  EXPECT_TRUE(std::filesystem::exists(live));
  std::filesystem::remove(live);
  std::filesystem::remove(left);
  std::filesystem::remove_all(dir);
}

}  // namespace
