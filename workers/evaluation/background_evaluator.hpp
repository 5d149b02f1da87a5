// The job's evaluations (eval.csv, best.qcrl), run off the runner's loop: an evaluation
// flies several episodes and can take seconds, during which the runner must keep reaping,
// respawning and checking heartbeats. So each one runs in a forked child process that
// flies a snapshot of the policy (EvalLog::measure) and sends the EvalSummary back through a
// pipe; the runner records it (EvalLog::record), so eval.csv and best.qcrl are written by
// one process only, in order, with best.qcrl replaced atomically as before.
//
// At most one evaluation runs at a time: one that falls due meanwhile starts, from a fresh
// snapshot, as soon as the running one is recorded (a slow evaluation thins the schedule
// out instead of queueing stale policies). The child gets the snapshot by fork and never
// sees the shared-memory segment: it leaves with _exit (workers/supervision/child_process.hpp).
//
// Used by the runner's thread only; not thread-safe. Only finish() waits.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "policy/checkpoint.hpp"
#include "sim/env_factory.hpp"
#include "workers/supervision/update_schedule.hpp"
#include "workers/training/training_run.hpp"

namespace quadcrl::workers {

class BackgroundEvaluator {
 public:
  // Every `budget.eval_every` (≥ 1) updates after `updates`, `budget.eval_episodes` episodes
  // of `task`. With `idle_cores_for_s` > 0 the child runs under SCHED_IDLE, only on a core
  // the workers leave idle, for up to that many seconds, then at normal priority. A sync job
  // wants that — a slice taken from one of its workers keeps every other one waiting at the
  // next barrier, and its barriers leave idle time enough — while async workers never wait,
  // so there it would starve (0: normal priority from the start). The limit is for a machine
  // that other work keeps busy, where the idle time never comes. Throws std::system_error
  // when eval.csv cannot be opened.
  BackgroundEvaluator(const std::filesystem::path& out_dir, const RunBudget& budget, std::string task, sim::EnvOptions env,
                      std::int64_t updates, double idle_cores_for_s = 0.0);
  ~BackgroundEvaluator();  // abandons a running evaluation: kills and reaps its child
  BackgroundEvaluator(const BackgroundEvaluator&) = delete;
  BackgroundEvaluator& operator=(const BackgroundEvaluator&) = delete;

  // Records the running evaluation if it has finished; then, if none runs and the
  // schedule (`updates`: the newest drained count) calls for one, starts one on what
  // `snapshot` returns (nullopt: skipped); raises a running one whose time on idle cores is
  // up. Returns at once. Throws std::runtime_error when
  // an evaluation failed (with its error), std::system_error when a file or fork fails.
  void poll(std::int64_t updates, const std::function<std::optional<policy::Checkpoint>()>& snapshot);
  // Waits for the running evaluation, if any, and records it; an evaluation on idle cores is
  // raised to normal priority for it.
  void finish();
  double best() const { return log_.best(); }

 private:
  void start(policy::Checkpoint snapshot);
  void raise_to_normal_priority();
  bool collect();  // reads what the child sent; true once it is recorded
  void record(int status);

  EvalLog log_;
  const std::string task_;
  const sim::EnvOptions env_;
  const double idle_cores_for_s_;
  UpdateSchedule schedule_;
  // The running evaluation: its child, the read end of its pipe, what it evaluates and
  // the bytes received so far.
  pid_t child_ = 0;
  bool idle_ = false;                              // the child runs under SCHED_IDLE
  std::chrono::steady_clock::time_point started_;  // the child
  int pipe_ = -1;
  policy::Checkpoint evaluating_;
  std::string received_;
};

}  // namespace quadcrl::workers
