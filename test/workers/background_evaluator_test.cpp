// The job's evaluations in a child process: a sync job's only on the cores its workers leave
// idle (SCHED_IDLE), an async job's at normal priority; either way they are recorded.
#include "workers/background_evaluator.hpp"

#include <sched.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "test/csv_rows.hpp"
#include "test/daemon/process_helpers.hpp"
#include "workers/serial_trainer.hpp"

namespace quadcrl::workers {
namespace {

int evaluation_scheduler(bool on_idle_cores, const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("quadcrl-evaluator-" + name + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  TrainerConfig config;
  config.task = "hover";
  config.network = policy::Trunk::kLstm;
  const policy::Checkpoint fresh = SerialTrainer(config).checkpoint();
  RunBudget budget;
  budget.eval_every = 1;
  budget.eval_episodes = 3;
  BackgroundEvaluator evaluations(dir, budget, config.task, config.env, 0, on_idle_cores);
  evaluations.poll(1, [&] { return fresh; });
  const std::vector<pid_t> children = test::children_of(::getpid());
  EXPECT_EQ(children.size(), 1u);
  const int scheduler = children.empty() ? -1 : ::sched_getscheduler(children.front());
  evaluations.finish();
  EXPECT_EQ(testing::csv_rows(dir / "eval.csv"), 1);  // measured and recorded all the same
  std::filesystem::remove_all(dir);
  return scheduler;
}

TEST(BackgroundEvaluator, ASyncJobEvaluatesOnlyOnIdleCores) { EXPECT_EQ(evaluation_scheduler(true, "idle"), SCHED_IDLE); }

TEST(BackgroundEvaluator, AnAsyncJobEvaluatesAtNormalPriority) {
  EXPECT_EQ(evaluation_scheduler(false, "normal"), SCHED_OTHER);
}

}  // namespace
}  // namespace quadcrl::workers
