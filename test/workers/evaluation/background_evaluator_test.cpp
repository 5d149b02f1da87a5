// The job's evaluations in a child process: a sync job's only on the cores its workers leave
// idle (SCHED_IDLE), and only for a while, an async job's at normal priority; either way they
// are recorded, and a job that ends does not wait for idle cores.
#include "workers/evaluation/background_evaluator.hpp"

#include <sched.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "test/csv_rows.hpp"
#include "test/daemon/process_helpers.hpp"
#include "workers/training/serial_trainer.hpp"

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

  BackgroundEvaluator evaluator(double idle_cores_for_s) const {
    return BackgroundEvaluator(dir_, budget_, config_.task, config_.env, 0, idle_cores_for_s);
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

int evaluation_scheduler(double idle_cores_for_s, const std::string& name) {
  const EvaluationRig rig(name);
  BackgroundEvaluator evaluations = rig.evaluator(idle_cores_for_s);
  rig.start(evaluations);
  const std::vector<pid_t> children = test::children_of(::getpid());
  EXPECT_EQ(children.size(), 1u);
  const int scheduler = children.empty() ? -1 : ::sched_getscheduler(children.front());
  evaluations.finish();
  EXPECT_EQ(rig.recorded(), 1);  // measured and recorded all the same
  return scheduler;
}

TEST(BackgroundEvaluator, ASyncJobEvaluatesOnlyOnIdleCores) { EXPECT_EQ(evaluation_scheduler(30.0, "idle"), SCHED_IDLE); }

TEST(BackgroundEvaluator, AnAsyncJobEvaluatesAtNormalPriority) { EXPECT_EQ(evaluation_scheduler(0.0, "normal"), SCHED_OTHER); }

// One core for this thread and the children it forks, kept busy by a thread at normal
// priority once hog() is called: under SCHED_IDLE an evaluation gets next to none of it
// (≈ 0.3 %: its flights would take minutes). Fork before hog(): a child of one thread.
class OneBusyCore {
 public:
  OneBusyCore() {
    EXPECT_EQ(::sched_getaffinity(0, sizeof all_, &all_), 0);
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(::sched_getcpu(), &one);
    EXPECT_EQ(::sched_setaffinity(0, sizeof one, &one), 0);
  }
  ~OneBusyCore() {
    done_ = true;
    if (hog_.joinable()) hog_.join();
    ::sched_setaffinity(0, sizeof all_, &all_);
  }
  void hog() {
    hog_ = std::thread([this] {
      while (!done_.load(std::memory_order_relaxed)) {
      }
    });
  }

 private:
  cpu_set_t all_;
  std::atomic<bool> done_{false};
  std::thread hog_;
};

int scheduler_of_the_child() {
  const std::vector<pid_t> children = test::children_of(::getpid());
  return children.size() == 1 ? ::sched_getscheduler(children.front()) : -1;
}

// An evaluation on idle cores for up to `idle_s`, started on one core that a thread then
// keeps busy.
struct EvaluationOnABusyCore {
  EvaluationOnABusyCore(const std::string& name, double idle_s) : rig(name), evaluations(rig.evaluator(idle_s)) {
    rig.start(evaluations);
    core.hog();
  }
  const EvaluationRig rig;
  OneBusyCore core;  // before the evaluation starts, so that its child is pinned too
  BackgroundEvaluator evaluations;
};

TEST(BackgroundEvaluator, AnEndingJobDoesNotWaitForIdleCores) {
  EvaluationOnABusyCore busy("ending", 30.0);
  const auto begin = std::chrono::steady_clock::now();
  busy.evaluations.finish();
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  EXPECT_EQ(busy.rig.recorded(), 1);
  EXPECT_LT(waited, 10.0);  // 0.2 s here; 25 s without the raise
}

// On a core other work keeps busy the evaluation gets no idle time: once its 0.5 s on idle
// cores are up, it runs at normal priority and is recorded.
TEST(BackgroundEvaluator, AnEvaluationWhoseTimeOnIdleCoresIsUpIsRaised) {
  EvaluationOnABusyCore busy("raised", 0.5);
  const auto none = [] { return std::optional<policy::Checkpoint>(); };
  busy.evaluations.poll(1, none);
  EXPECT_EQ(scheduler_of_the_child(), SCHED_IDLE);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  busy.evaluations.poll(1, none);
  EXPECT_EQ(scheduler_of_the_child(), SCHED_OTHER);
  const auto raised = std::chrono::steady_clock::now();
  while (busy.rig.recorded() == 0 && std::chrono::steady_clock::now() - raised < std::chrono::seconds(10)) {
    busy.evaluations.poll(1, none);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(busy.rig.recorded(), 1);  // ≈ 0.2 s after the raise here; not within 10 s under SCHED_IDLE
}

}  // namespace
}  // namespace quadcrl::workers
