// A whole training run around a trainer: iterate until the step or time budget is spent or
// `stop` is raised, append a metrics.csv row per update, write checkpoints atomically
// (every `checkpoint_every` updates and at the end), and report progress.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>

#include "workers/serial_trainer.hpp"

namespace quadcrl::workers {

struct RunBudget {
  std::int64_t max_steps = 1'000'000;  // env steps, counted across resumes
  double max_seconds = 0.0;            // wall-clock of this run; 0 = no limit
  int checkpoint_every = 10;           // updates
};

// The columns of metrics.csv, in order.
inline constexpr const char* kMetricsHeader =
    "wall_s,env_steps,updates,mean_return,mean_episode_s,kl,entropy,value_loss,steps_per_s";

struct RunResult {
  policy::TrainingCounters counters;
  double last_mean_return = 0.0;
  bool stopped = false;  // by `stop`, not by the budget
  std::filesystem::path checkpoint;
};

// Writes DIR/metrics.csv (appending when resuming) and DIR/checkpoint.qcrl. Throws
// std::system_error when DIR or its files cannot be written.
RunResult run_training(SerialTrainer& trainer, const RunBudget& budget, const std::filesystem::path& out_dir,
                       const std::atomic<bool>& stop, const std::function<void(const UpdateReport&)>& on_update);

}  // namespace quadcrl::workers
