// The job's rollout worker processes: forks them, reaps the ones that exit, respawns one
// that died (at most `max_respawns` times within any `respawn_window_s` seconds, so that a
// long job survives a death now and then while a worker that keeps dying fails the job with
// the reason; in sync mode the group's round is aborted first so the survivors do not wait
// for the dead one), and kills one whose heartbeat in the store stopped. The destructor
// kills and reaps every worker.
//
// It reaps only its own workers (waitpid by pid), so other children of the runner, such as
// a background evaluation, are left to their owners. Used by the runner's thread only; not
// thread-safe. Every call returns at once (no call waits for a worker, except kill_all).
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <deque>
#include <functional>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "shm/parameter_store.hpp"
#include "workers/supervision/log_line.hpp"

namespace quadcrl::workers {

struct WorkerPoolConfig {
  int workers = 2;
  bool sync_group = false;             // the workers are one sync group (workers/concurrent/sync_worker.hpp)
  int max_respawns = 3;                // respawns allowed within any
  double respawn_window_s = 60.0;      // seconds (RespawnBudget)
  double heartbeat_timeout_s = 600.0;  // no finished update for this long: the worker is killed
  std::int64_t max_steps = 0;          // a clean exit once the store reaches it is the end, not a death
  std::function<std::int64_t()> respawn_clock = monotonic_ns;  // nanoseconds; tests step their own
};

// The respawns of the last `window_s` seconds, at most `max_respawns` of them.
class RespawnBudget {
 public:
  RespawnBudget(int max_respawns, double window_s);
  // Counts a respawn at `now_ns` and returns true if fewer than `max_respawns` happened in the
  // window before it; false (counting nothing) otherwise.
  bool take(std::int64_t now_ns);
  int in_window() const { return static_cast<int>(times_.size()); }  // as of the last take()
  // "(2 of 3 in the last 60 s)", after a take() that allowed one.
  std::string taken_text() const;
  // "3 respawns in the last 60 s already (max_respawns per respawn_window)", after one that did not.
  std::string exhausted_text(const std::string& what) const;

 private:
  const int max_respawns_;
  const double window_s_;
  const std::int64_t window_ns_;
  std::deque<std::int64_t> times_;  // the respawns within the window, oldest first
};

class WorkerPool {
 public:
  // `run_worker(k)` is worker k's whole life in the child; it returns the exit code. `store`
  // and `log` must outlive the pool.
  WorkerPool(const WorkerPoolConfig& config, shm::ParameterStore& store, std::function<int(int)> run_worker, const LogLine& log);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void spawn_all();
  // Collects every exited worker; respawns one that died unless `stopping`. Throws
  // std::runtime_error (after asking the store to stop) when the respawn budget is spent.
  void reap(bool stopping);
  // Kills (SIGKILL) the workers whose heartbeat is older than the timeout; the next reap()
  // respawns them. Does nothing while `stopping`.
  void check_heartbeats(bool stopping);
  int running() const;
  void kill_all();

 private:
  void spawn(int k);
  void on_exit(int k, pid_t pid, int status, bool stopping);
  void restart_round_without(int k);

  const WorkerPoolConfig config_;
  shm::ParameterStore& store_;
  const std::function<int(int)> run_worker_;
  const LogLine& log_;
  std::vector<pid_t> pids_;
  std::vector<char> silent_;  // killed for its lost heartbeat, until respawned
  RespawnBudget respawns_;
};

}  // namespace quadcrl::workers
