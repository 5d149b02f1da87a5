// The job's evaluations in a child process: a sync job's only on the cores its workers leave
// idle (SCHED_IDLE), an async job's at normal priority; either way they are recorded, and a
// job that ends does not wait for idle cores.
#include "workers/background_evaluator.hpp"

#include <sched.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "test/csv_rows.hpp"
#include "test/daemon/process_helpers.hpp"
#include "workers/serial_trainer.hpp"

namespace quadcrl::workers {
namespace {

// Three evaluation flights of a fresh LSTM hover policy into a folder of its own.
class EvaluationRig {
 public:
  explicit EvaluationRig(const std::string& name)
      : dir_(std::filesystem::temp_directory_path() / ("quadcrl-evaluator-" + name + std::to_string(::getpid()))) {
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    config_.task = "hover";
    config_.network = policy::Trunk::kLstm;
    fresh_ = SerialTrainer(config_).checkpoint();
    budget_.eval_every = 1;
    budget_.eval_episodes = 3;
  }
  ~EvaluationRig() { std::filesystem::remove_all(dir_); }

  BackgroundEvaluator evaluator(bool on_idle_cores) const {
    return BackgroundEvaluator(dir_, budget_, config_.task, config_.env, 0, on_idle_cores);
  }
  // Starts one evaluation in a child of `evaluations`.
  void start(BackgroundEvaluator& evaluations) const {
    evaluations.poll(1, [&] { return fresh_; });
  }
  int recorded() const { return testing::csv_rows(dir_ / "eval.csv"); }

 private:
  std::filesystem::path dir_;
  TrainerConfig config_;
  policy::Checkpoint fresh_;
  RunBudget budget_;
};

int evaluation_scheduler(bool on_idle_cores, const std::string& name) {
  const EvaluationRig rig(name);
  BackgroundEvaluator evaluations = rig.evaluator(on_idle_cores);
  rig.start(evaluations);
  const std::vector<pid_t> children = test::children_of(::getpid());
  EXPECT_EQ(children.size(), 1u);
  const int scheduler = children.empty() ? -1 : ::sched_getscheduler(children.front());
  evaluations.finish();
  EXPECT_EQ(rig.recorded(), 1);  // measured and recorded all the same
  return scheduler;
}

TEST(BackgroundEvaluator, ASyncJobEvaluatesOnlyOnIdleCores) { EXPECT_EQ(evaluation_scheduler(true, "idle"), SCHED_IDLE); }

TEST(BackgroundEvaluator, AnAsyncJobEvaluatesAtNormalPriority) {
  EXPECT_EQ(evaluation_scheduler(false, "normal"), SCHED_OTHER);
}

// One core, kept busy by a thread at normal priority: under SCHED_IDLE the evaluation gets
// next to none of it (≈ 0.3 %: its flights would take minutes), so finish() raises it.
TEST(BackgroundEvaluator, AnEndingJobDoesNotWaitForIdleCores) {
  const EvaluationRig rig("ending");
  cpu_set_t all, one;
  ASSERT_EQ(::sched_getaffinity(0, sizeof all, &all), 0);
  CPU_ZERO(&one);
  CPU_SET(::sched_getcpu(), &one);
  ASSERT_EQ(::sched_setaffinity(0, sizeof one, &one), 0);  // this thread, the child and the hog
  BackgroundEvaluator evaluations = rig.evaluator(true);
  rig.start(evaluations);  // forked before the hog starts: a child of one thread
  std::atomic<bool> done{false};
  std::thread hog([&] {
    while (!done.load(std::memory_order_relaxed)) {
    }
  });
  const auto begin = std::chrono::steady_clock::now();
  evaluations.finish();
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  done = true;
  hog.join();
  ::sched_setaffinity(0, sizeof all, &all);
  EXPECT_EQ(rig.recorded(), 1);
  EXPECT_LT(waited, 10.0);  // 0.2 s here; 25 s without the raise
}

}  // namespace
}  // namespace quadcrl::workers
