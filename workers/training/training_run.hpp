// A whole training run around a trainer: iterate until the step or time budget is spent or
// `stop` is raised, append a metrics.csv row per update, write checkpoints atomically
// (every `checkpoint_every` updates and at the end), and report progress.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>

#include "workers/training/metrics_rows.hpp"
#include "workers/training/serial_trainer.hpp"

namespace quadcrl::workers {

// Raised from outside (a signal handler, the daemon) and read between updates: `stop` ends
// the run with a final checkpoint; `checkpoint_now` writes one and is cleared.
struct RunSignals {
  std::atomic<bool> stop{false};
  std::atomic<bool> checkpoint_now{false};
};

struct RunBudget {
  std::int64_t max_steps = 1'000'000;  // env steps, counted across resumes
  double max_seconds = 0.0;            // wall-clock of this run; 0 = no limit
  int checkpoint_every = 10;           // updates
  int keep_checkpoints = 3;            // checkpoint.qcrl and this many − 1 older ones
  // Every `eval_every` updates (0: never) fly the mean-action policy for `eval_episodes`
  // fixed-seed episodes, append a row to eval.csv and keep the best policy in best.qcrl.
  int eval_every = 0;
  int eval_episodes = 5;
};

struct RunResult {
  policy::TrainingCounters counters;
  double last_mean_return = 0.0;
  double best_eval_return = 0.0;  // when evaluating
  bool stopped = false;           // by `stop`, not by the budget
  std::filesystem::path checkpoint;
};

// metrics.csv: one row per update, appended (resumed runs continue the file).
class MetricsLog {
 public:
  explicit MetricsLog(const std::filesystem::path& path);  // throws std::system_error
  void append(const UpdateReport& report);

 private:
  std::filesystem::path path_;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_;
};

// What one evaluation measured: a row of eval.csv (trivially copyable, so a forked
// evaluation can send it through a pipe).
struct EvalSummary {
  double mean_return = 0.0, min_return = 0.0, mean_steps = 0.0, best_half_mean = 0.0;
};

// eval.csv and best.qcrl: flies a checkpoint's mean action on fixed seeds and keeps the best.
// A run that continues a folder (a resumed job) starts from the score of its best.qcrl, read
// from eval.csv's row of best.qcrl's update, so no worse evaluation replaces it.
// The two halves of evaluate() can run in different processes: measure() only flies (it
// touches no file), record() only writes.
class EvalLog {
 public:
  // Mean-action episodes on the seeds kFirstSeed, kFirstSeed + 1, …, the same every time, so
  // successive evaluations are comparable.
  static constexpr std::uint64_t kFirstSeed = 1'000'000'007;

  EvalLog(const std::filesystem::path& out_dir, int episodes);
  // measure() then record(); returns the evaluated mean return.
  double evaluate(const policy::Checkpoint& checkpoint, const std::string& task, const sim::EnvOptions& env);
  EvalSummary measure(const policy::Checkpoint& checkpoint, const std::string& task, const sim::EnvOptions& env) const;
  // Appends the row of `checkpoint`'s counters and keeps `checkpoint` as best.qcrl if it is
  // the best so far; returns the mean return.
  double record(const policy::Checkpoint& checkpoint, const EvalSummary& summary);
  double best() const { return best_; }

 private:
  std::filesystem::path dir_;
  int episodes_;
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file_;
  double best_;
};

// A run resumed from a checkpoint of `updates` into DIR: metrics.csv and eval.csv lose the
// rows past it, which the run logs again, so each update has one row (best.qcrl's score
// stays in best.csv). Rewritten atomically; throws std::system_error.
void trim_logs_to(const std::filesystem::path& out_dir, std::int64_t updates);

// Writes DIR/metrics.csv (appending when resuming), DIR/checkpoint.qcrl and, when
// evaluating, DIR/eval.csv and DIR/best.qcrl. Throws
// std::system_error when DIR or its files cannot be written.
RunResult run_training(SerialTrainer& trainer, const RunBudget& budget, const std::filesystem::path& out_dir, RunSignals& signals,
                       const std::function<void(const UpdateReport&)>& on_update);

}  // namespace quadcrl::workers
