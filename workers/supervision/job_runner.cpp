#include "workers/supervision/job_runner.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <string_view>
#include <thread>

#include "core/clock.hpp"
#include "core/process_identity.hpp"
#include "shm/parameter_store.hpp"
#include "shm/sync_group.hpp"
#include "workers/concurrent/async_worker.hpp"
#include "workers/concurrent/shared_state.hpp"
#include "workers/concurrent/sync_worker.hpp"
#include "workers/evaluation/background_evaluator.hpp"
#include "workers/mpi/mpi_proxy.hpp"
#include "workers/supervision/metrics_drain.hpp"
#include "workers/supervision/worker_pool.hpp"
#include "workers/training/checkpointer.hpp"

namespace quadcrl::workers {

namespace {

// How long a sync job's evaluation runs on idle cores only (BackgroundEvaluator). On a
// machine with nothing else to do, one takes about a second in the time the workers' barriers
// leave idle; one that has not finished in 30 s is on cores other work keeps busy, and
// eval.csv would otherwise wait for the job's end.
constexpr double kSyncEvaluationOnIdleCoresS = 30.0;

// The initial parameters, sizes and statistics of the job, fresh or from a checkpoint.
policy::Checkpoint initial_state(const TrainerConfig& c, std::optional<policy::Checkpoint> resume) {
  if (resume) {
    if (resume->task != c.task)
      throw std::invalid_argument("checkpoint was trained on '" + resume->task + "', not '" + c.task + "'");
    return std::move(*resume);
  }
  const sim::EnvSpec spec = sim::make_env(c.task, c.env)->spec();  // built and dropped before any fork
  policy::Checkpoint s;
  s.task = c.task;
  s.policy = policy_spec_for(c, spec);
  s.value = value_spec_for(c, s.policy);
  const policy::GaussianPolicy<float> policy(s.policy);
  const policy::ValueFunction value(s.value);
  s.theta.resize(policy.parameter_count());
  s.phi.resize(value.parameter_count());
  policy.initialize(s.theta, c.seed);
  value.initialize(s.phi, c.seed + 1);
  s.normalizer = policy::ObservationNormalizer(spec.observation_size);
  return s;
}

// The segment of a job `quadcrl train` runs: "train-<pid>". Those of earlier trains whose
// process is gone are removed first — a runner or an MPI rank killed with SIGKILL cannot remove
// its own, and no later process takes a dead one's name.
std::string train_store_name(const LogLine& log) {
  constexpr std::string_view kPrefix = "quadcrl.train-";
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/shm", error)) {
    const std::string file = entry.path().filename();
    if (!file.starts_with(kPrefix)) continue;
    pid_t pid = 0;
    const auto [end, parsed] = std::from_chars(file.data() + kPrefix.size(), file.data() + file.size(), pid);
    if (parsed != std::errc() || end != file.data() + file.size() || pid <= 0) continue;
    if (pid_alive(pid)) continue;
    if (shm::ParameterStore::remove("train-" + std::to_string(pid)))
      log("removed /dev/shm/" + file + ", left by process " + std::to_string(pid) + ", which is gone");
  }
  return "train-" + std::to_string(::getpid());
}

// The run loop: composes the pool, the metrics drain, the checkpointer and the evaluator,
// and decides when to stop. No step of a round waits for a child (evaluations run in their
// own process), so a dead or silent worker is noticed within a round of ~20 ms.
class Supervisor {
  using Clock = SteadyClock;

 public:
  Supervisor(const WorkerJobConfig& config, policy::Checkpoint state, const std::filesystem::path& out_dir, const LogLine& log)
      : config_(config),
        state_(std::move(state)),
        layout_(layout_for(config, state_)),
        job_id_(config.job_id.empty() ? train_store_name(log) : config.job_id),
        store_(shm::ParameterStore::create(job_id_, layout_)),
        out_dir_(out_dir),
        log_(log),
        pool_(
            pool_config(config), store_, [this](int k) { return run_worker(k); }, log),
        start_(Clock::now()) {
    write_state(store_, state_);
    if (!config.world.distributed()) return;
    if (config.mode == WorkerMode::kSync) shm::add_sync_proxy(store_);
    proxy_.emplace(
        job_id_, layout_, config.world,
        MpiProxyConfig{config.mode == WorkerMode::kSync, config.workers, config.budget.max_steps, config.heartbeat_timeout_s});
  }

  RunResult run(RunSignals& signals, const std::function<void(const UpdateReport&)>& on_update) {
    if (config_.world.rank != 0) return run_without_output(signals);
    MetricsDrain metrics(store_, out_dir_ / "metrics.csv", state_.counters, start_, log_);
    Checkpointer checkpoints(out_dir_ / "checkpoint.qcrl", config_.budget.checkpoint_every, config_.budget.keep_checkpoints,
                             state_.counters.updates);
    std::optional<BackgroundEvaluator> evals;
    if (config_.budget.eval_every > 0)
      evals.emplace(out_dir_, config_.budget, config_.trainer.task, config_.trainer.env, state_.counters.updates,
                    config_.mode == WorkerMode::kSync ? kSyncEvaluationOnIdleCoresS : 0.0);
    std::int64_t updates = state_.counters.updates;  // the newest drained
    supervise(signals, [&](bool stopping) {
      updates = std::max(updates, metrics.drain(on_update));
      checkpoints.save_if_due(updates, signals.checkpoint_now.exchange(false), [&] { return snapshot("a checkpoint"); });
      // No new evaluation once stopping: the last one started is finished below.
      if (evals) evals->poll(stopping ? -1 : updates, [&] { return snapshot("an evaluation"); });
    });
    // The workers are gone, the last of their records maybe still in the ring (published
    // after this round's drain, or more than one drain takes).
    metrics.drain_all(on_update);
    return finish(signals, metrics, checkpoints, evals);
  }

 private:
  static shm::StoreLayout layout_for(const WorkerJobConfig& config, const policy::Checkpoint& state) {
    const auto theta = static_cast<std::int64_t>(state.theta.size()), phi = static_cast<std::int64_t>(state.phi.size());
    const int observations = state.policy.observation_size;
    const std::int64_t sync = config.mode == WorkerMode::kSync ? sync_buffer_size(theta, phi, observations) : 0;
    const bool proxied = config.mode == WorkerMode::kSync && config.world.distributed();  // the last member
    return {theta, phi, config.workers + (proxied ? 1 : 0), 4096, observations, sync};
  }

  static WorkerPoolConfig pool_config(const WorkerJobConfig& c) {
    return {.workers = c.workers,
            .sync_group = c.mode == WorkerMode::kSync,
            .max_respawns = c.max_respawns,
            .respawn_window_s = c.respawn_window_s,
            .heartbeat_timeout_s = c.heartbeat_timeout_s,
            .max_steps = c.budget.max_steps};
  }

  int run_worker(int k) {
    const JobShare share{config_.world.rank * config_.workers, config_.world.size * config_.workers};
    return config_.mode == WorkerMode::kSync
               ? run_sync_worker(job_id_, layout_, config_.trainer, k, share, config_.budget.max_steps)
               : run_async_worker(job_id_, layout_, config_.trainer, config_.async_update, k, share, config_.budget.max_steps);
  }

  // The rounds until the workers (and the proxy) are done; `outputs(stopping)` first in each.
  void supervise(RunSignals& signals, const std::function<void(bool)>& outputs) {
    pool_.spawn_all();
    bool stopping = false;
    Clock::time_point stop_time;
    for (;;) {
      outputs(stopping);
      // A stop signal may have reached the workers too (mpirun signals a rank's process
      // group): workers it killed are part of the stop, not crashes to respawn.
      pool_.reap(stopping || signals.stop.load());
      pool_.check_heartbeats(stopping);
      throw_if_proxy_failed();
      if (!stopping && should_stop(signals)) {
        stopping = true;
        stop_time = Clock::now();
        store_.request_stop();
      }
      if (stopping && pool_.running() == 0) break;
      if (stopping && seconds_since(stop_time) > kStopTimeoutS) {
        log_("workers did not stop within " + std::to_string(static_cast<int>(kStopTimeoutS)) + " s; killing them");
        pool_.kill_all();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (!proxy_) return;
    proxy_->finish();
    throw_if_proxy_failed();
    if (config_.world.rank == 0) log_("MPI, rank 0: " + proxy_->traffic().summary());
  }

  void throw_if_proxy_failed() const {
    if (!proxy_) return;
    if (const std::string error = proxy_->error(); !error.empty()) throw std::runtime_error(error);
  }

  // A rank other than 0: its workers' records went to rank 0 (async) or are rank 0's too
  // (sync, whose reports cover every host's batch); it writes nothing.
  RunResult run_without_output(RunSignals& signals) {
    supervise(signals, [](bool) {});
    RunResult result;
    result.counters = snapshot_state(store_, state_, wall_s()).value_or(state_).counters;
    result.stopped = signals.stop.load();
    return result;
  }

  double wall_s() const { return state_.counters.wall_s + seconds_since(start_); }

  bool should_stop(const RunSignals& signals) {
    const double elapsed = seconds_since(start_);
    return store_.env_steps().load() >= config_.budget.max_steps || signals.stop.load() || store_.stop_requested() ||
           (config_.budget.max_seconds > 0 && elapsed >= config_.budget.max_seconds);
  }

  std::optional<policy::Checkpoint> snapshot(const std::string& purpose) {
    auto state = snapshot_state(store_, state_, wall_s());
    if (!state) log_("skipped " + purpose + ": the parameters were being published by a worker that did not finish");
    return state;
  }

  // After the workers stopped: the last evaluation is recorded, then the final checkpoint.
  RunResult finish(const RunSignals& signals, const MetricsDrain& metrics, const Checkpointer& checkpoints,
                   std::optional<BackgroundEvaluator>& evals) {
    RunResult result;
    result.checkpoint = checkpoints.path();
    result.last_mean_return = metrics.last_mean_return();
    if (evals) {
      evals->finish();
      result.best_eval_return = evals->best();
    }
    const std::optional<policy::Checkpoint> last = snapshot_state(store_, state_, wall_s());
    if (!last)
      throw std::runtime_error("the workers' last published state is incomplete (its writer died); " +
                               result.checkpoint.string() + " holds the last complete one");
    checkpoints.save(*last);
    result.counters = last->counters;
    result.stopped = signals.stop.load();
    return result;
  }

  const WorkerJobConfig& config_;
  const policy::Checkpoint state_;
  const shm::StoreLayout layout_;
  const std::string job_id_;
  shm::ParameterStore store_;  // outlives the pool: the workers are killed before it is removed
  const std::filesystem::path out_dir_;
  const LogLine& log_;
  WorkerPool pool_;
  const Clock::time_point start_;
  std::optional<MpiProxy> proxy_;  // on several hosts; joined before the pool kills the workers
};

}  // namespace

RunResult run_worker_training(const WorkerJobConfig& config, std::optional<policy::Checkpoint> resume,
                              const std::filesystem::path& out_dir, RunSignals& signals,
                              const std::function<void(const UpdateReport&)>& on_update, const LogLine& log) {
  if (config.workers < 1 || config.workers > shm::kMaxWorkers)
    throw std::invalid_argument("workers must be in [1, " + std::to_string(shm::kMaxWorkers) + "]");
  config.trainer.validate();
  policy::Checkpoint state = initial_state(config.trainer, std::move(resume));
  check_same_on_every_rank(config.world, "--workers", config.workers);
  check_same_on_every_rank(config.world, "the starting θ's CRC-32", policy::parameters_crc(state.theta));
  if (config.world.rank == 0) std::filesystem::create_directories(out_dir);
  Supervisor supervisor(config, std::move(state), out_dir, log);
  return supervisor.run(signals, on_update);
}

}  // namespace quadcrl::workers
