// The job runner of concurrent training: creates the job's shared-memory segment, forks N
// rollout workers — asynchronous (workers/async_worker.hpp) or synchronous
// (workers/sync_worker.hpp) — and supervises them: reaps and respawns a worker that dies
// (bounded retries, then the job fails with the reason; in sync mode the group's round is
// aborted and restarted first), kills one whose heartbeat stops, drains the metrics ring into
// metrics.csv, writes checkpoints atomically from a consistent copy of θ and φ, and on every
// exit path stops the workers and removes the segment. Used by `quadcrl train --mode
// async|sync` now and by the daemon later. Not thread-safe.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "policy/checkpoint.hpp"
#include "workers/training_run.hpp"

namespace quadcrl::workers {

enum class WorkerMode { kAsync, kSync };

struct WorkerJobConfig {
  TrainerConfig trainer;
  WorkerMode mode = WorkerMode::kAsync;
  int workers = 2;
  RunBudget budget;
  std::string job_id;  // the segment is quadcrl.<job_id>; empty: "train-<pid>"
  int max_respawns = 3;
  double heartbeat_timeout_s = 600.0;  // no finished update for this long: the worker is killed
};

using LogLine = std::function<void(const std::string&)>;

// Throws std::runtime_error when a worker keeps failing (with its last error), and whatever
// creating the segment or writing the output throws; the segment is removed either way.
RunResult run_worker_training(const WorkerJobConfig& config, std::optional<policy::Checkpoint> resume,
                             const std::filesystem::path& out_dir, RunSignals& signals,
                             const std::function<void(const UpdateReport&)>& on_update, const LogLine& log);

}  // namespace quadcrl::workers
