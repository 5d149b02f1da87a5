// The job runner of concurrent training: creates the job's shared-memory segment, forks N
// rollout workers — asynchronous (workers/concurrent/async_worker.hpp) or synchronous
// (workers/concurrent/sync_worker.hpp) — and supervises them until the budget is spent or it is told to
// stop; on every exit path it stops the workers and removes the segment. Used by
// `quadcrl train --mode async|sync` and by the daemon's job processes.
//
// The supervision is split by duty, each part in its own file and driven from one loop
// (a round every ~20 ms; no step of it waits for a child process):
//   workers/supervision/worker_pool.hpp          fork, reap, respawn (at a bounded rate) and kill on heartbeat loss
//   workers/supervision/metrics_drain.hpp        the metrics ring into metrics.csv and progress reports
//   workers/training/checkpointer.hpp         checkpoint.qcrl from consistent copies (shared_state.hpp)
//   workers/evaluation/background_evaluator.hpp eval.csv and best.qcrl, each evaluation in a forked child
//   workers/mpi/mpi_proxy.hpp            on several hosts (mpirun): the thread that talks to the other ranks
// Not thread-safe; call from a single-threaded process (it forks), or from the main thread of
// an MPI rank (whose proxy thread does not fork).
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "policy/checkpoint.hpp"
#include "workers/concurrent/async_update.hpp"
#include "workers/mpi/mpi_world.hpp"
#include "workers/supervision/log_line.hpp"
#include "workers/training/training_run.hpp"

namespace quadcrl::workers {

// How long a job's stop may take — its workers finishing their updates, its last checkpoint —
// before its processes are killed: the runner's wait for its workers and the daemon's for a
// job process.
inline constexpr double kStopTimeoutS = 120.0;

enum class WorkerMode { kAsync, kSync };

struct WorkerJobConfig {
  TrainerConfig trainer;
  WorkerMode mode = WorkerMode::kAsync;
  int workers = 2;
  RunBudget budget;
  AsyncUpdateRule async_update;        // async mode: how a worker's change enters θ, φ
  std::string job_id;                  // the segment is quadcrl.<job_id>; empty: "train-<pid>"
  int max_respawns = 3;                // respawns of dead workers within any
  double respawn_window_s = 60.0;      // seconds; one more ends the job
  double heartbeat_timeout_s = 600.0;  // no finished update for this long: the worker is killed
  // The job's ranks under mpirun (workers/mpi/mpi_world.hpp); only rank 0 writes into `out_dir`.
  MpiWorld world;
};

// Throws std::runtime_error when a worker keeps failing (with its last error) or, on several
// hosts, when a worker dies (a sync round cannot restart on one host) or the ranks cannot
// reach one another, and whatever creating the segment or writing the output throws; the
// segment is removed either way. The caller of a rank must then end the other ranks
// (MpiSession::abort).
RunResult run_worker_training(const WorkerJobConfig& config, std::optional<policy::Checkpoint> resume,
                              const std::filesystem::path& out_dir, RunSignals& signals,
                              const std::function<void(const UpdateReport&)>& on_update, const LogLine& log);

}  // namespace quadcrl::workers
