#include "workers/job_runner.hpp"

#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <vector>

#include "shm/parameter_store.hpp"
#include "shm/sync_group.hpp"
#include "workers/async_worker.hpp"
#include "workers/sync_worker.hpp"
#include "workers/worker_process.hpp"

namespace quadcrl::workers {

namespace {

using Clock = std::chrono::steady_clock;

std::string describe_exit(int status) {
  if (WIFSIGNALED(status)) return "killed by signal " + std::to_string(WTERMSIG(status));
  return "exited with code " + std::to_string(WEXITSTATUS(status));
}

// The initial parameters, sizes and statistics of the job, fresh or from a checkpoint.
policy::Checkpoint initial_state(const TrainerConfig& c, std::optional<policy::Checkpoint> resume) {
  if (resume) {
    if (resume->task != c.task) throw std::invalid_argument("checkpoint was trained on '" + resume->task + "', not '" + c.task + "'");
    return std::move(*resume);
  }
  const sim::EnvSpec spec = sim::make_env(c.task, c.env)->spec();  // built and dropped before any fork
  policy::Checkpoint s;
  s.task = c.task;
  s.policy = policy_spec_for(c.network, spec, c.initial_sigma);
  s.value = value_spec_for(s.policy);
  const policy::GaussianPolicy<float> policy(s.policy);
  const policy::ValueFunction value(s.value);
  s.theta.resize(policy.parameter_count());
  s.phi.resize(value.parameter_count());
  policy.initialize(s.theta, c.seed);
  value.initialize(s.phi, c.seed + 1);
  s.normalizer = policy::ObservationNormalizer(spec.observation_size);
  return s;
}

class Supervisor {
 public:
  Supervisor(const WorkerJobConfig& config, policy::Checkpoint state, const std::filesystem::path& out_dir, const LogLine& log)
      : config_(config),
        state_(std::move(state)),
        layout_(layout_for(config, state_)),
        job_id_(config.job_id.empty() ? "train-" + std::to_string(::getpid()) : config.job_id),
        store_(shm::ParameterStore::create(job_id_, layout_)),
        out_dir_(out_dir),
        log_(log),
        pids_(config.workers, 0),
        runner_pid_(::getpid()),
        start_(Clock::now()) {
    store_.write_theta(state_.theta);
    store_.write_phi(state_.phi);
    store_statistics(store_, state_.normalizer);
    store_.env_steps().store(state_.counters.env_steps);
    store_.updates().store(state_.counters.updates);
    steps_at_start_ = state_.counters.env_steps;
  }

  ~Supervisor() { kill_all(); }

  RunResult run(RunSignals& signals, const std::function<void(const UpdateReport&)>& on_update) {
    MetricsLog metrics(out_dir_ / "metrics.csv");
    std::optional<EvalLog> evals;
    if (config_.budget.eval_every > 0) evals.emplace(out_dir_, config_.budget.eval_episodes);
    for (int k = 0; k < config_.workers; ++k) spawn(k);
    RunResult result;
    result.checkpoint = out_dir_ / "checkpoint.qcrl";
    bool stopping = false;
    Clock::time_point stop_time;
    std::int64_t next_checkpoint = next_multiple(state_.counters.updates, config_.budget.checkpoint_every);
    std::int64_t next_eval = next_multiple(state_.counters.updates, std::max(config_.budget.eval_every, 1));
    for (;;) {
      // A bounded batch of records per round, then at most one checkpoint and one evaluation,
      // so that fast workers can never keep the runner from its stop and budget checks.
      shm::MetricsRecord record;
      std::int64_t dropped = 0, updates = -1;
      for (int k = 0; k < 1024 && store_.drain_one(record, dropped); ++k) {
        const UpdateReport r = report_of(record);
        metrics.append(r);
        result.last_mean_return = r.mean_return;
        updates = std::max(updates, r.counters.updates);
        if (on_update) on_update(r);
      }
      if (dropped > 0) log_("metrics: " + std::to_string(dropped) + " records were overwritten before they were read");
      if ((updates >= 0 && updates >= next_checkpoint) || signals.checkpoint_now.exchange(false)) {
        if (const auto now = snapshot()) policy::save_checkpoint(result.checkpoint, *now, config_.budget.keep_checkpoints);
        next_checkpoint = next_multiple(std::max(updates, next_checkpoint - 1), config_.budget.checkpoint_every);
      }
      if (evals && updates >= next_eval) {
        if (const auto now = snapshot()) evals->evaluate(*now, config_.trainer.task, config_.trainer.env);
        next_eval = next_multiple(updates, config_.budget.eval_every);
      }
      reap(stopping);
      check_heartbeats(stopping);
      const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
      if (!stopping && (store_.env_steps().load() >= config_.budget.max_steps || signals.stop.load() ||
                        (config_.budget.max_seconds > 0 && elapsed >= config_.budget.max_seconds))) {
        stopping = true;
        stop_time = Clock::now();
        store_.request_stop();
      }
      if (stopping && running() == 0) break;
      if (stopping && Clock::now() - stop_time > std::chrono::seconds(120)) {
        log_("workers did not stop within 120 s; killing them");
        kill_all();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    if (evals) result.best_eval_return = evals->best();
    const std::optional<policy::Checkpoint> last = snapshot();
    if (!last)
      throw std::runtime_error("the workers' last published state is incomplete (its writer died); " +
                               result.checkpoint.string() + " holds the last complete one");
    policy::save_checkpoint(result.checkpoint, *last, config_.budget.keep_checkpoints);
    result.counters = last->counters;
    result.stopped = signals.stop.load();
    return result;
  }

 private:
  static std::int64_t next_multiple(std::int64_t n, int every) { return (n / every + 1) * every; }

  static shm::StoreLayout layout_for(const WorkerJobConfig& config, const policy::Checkpoint& state) {
    const auto theta = static_cast<std::int64_t>(state.theta.size()), phi = static_cast<std::int64_t>(state.phi.size());
    const int observations = state.policy.observation_size;
    const std::int64_t sync = config.mode == WorkerMode::kSync ? sync_buffer_size(theta, phi, observations) : 0;
    return {theta, phi, config.workers, 4096, observations, sync};
  }

  int run_worker(int k) {
    return config_.mode == WorkerMode::kSync
               ? run_sync_worker(job_id_, layout_, config_.trainer, k, config_.budget.max_steps)
               : run_async_worker(job_id_, layout_, config_.trainer, k, config_.budget.max_steps);
  }

  void spawn(int k) {
    shm::WorkerSlot& slot = store_.slot(k);
    slot.heartbeat_ns.store(shm::monotonic_ns());
    const pid_t pid = ::fork();
    if (pid < 0) throw std::system_error(errno, std::generic_category(), "fork worker " + std::to_string(k));
    if (pid == 0) {
      // The child: default signal handling (Ctrl-C reaches the runner, which stops us), and
      // death with the runner, so no worker outlives a killed job.
      ::signal(SIGINT, SIG_IGN);
      ::signal(SIGTERM, SIG_DFL);
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != runner_pid_) ::_exit(1);
      int code = 1;
      try {
        code = run_worker(k);
      } catch (...) {
      }
      ::_exit(code);  // no destructors: the segment belongs to the runner
    }
    pids_[k] = pid;
  }

  int running() const {
    int n = 0;
    for (pid_t p : pids_) n += p > 0;
    return n;
  }

  void reap(bool stopping) {
    int status = 0;
    for (pid_t pid; (pid = ::waitpid(-1, &status, WNOHANG)) > 0;) {
      int k = 0;
      while (k < config_.workers && pids_[k] != pid) ++k;
      if (k == config_.workers) continue;
      pids_[k] = 0;
      const shm::WorkerSlot& slot = store_.slot(k);
      const bool clean = WIFEXITED(status) && WEXITSTATUS(status) == 0;
      if (clean && (stopping || store_.stop_requested() || store_.env_steps().load() >= config_.budget.max_steps)) continue;
      std::string why = "worker " + std::to_string(k) + " (pid " + std::to_string(pid) + ") " + describe_exit(status);
      if (slot.state.load() == shm::WorkerState::kFailed) why += ": " + std::string(slot.last_error);
      if (stopping) {
        log_(why);
        // The rest of a sync group would wait for it at the next barrier.
        if (config_.mode == WorkerMode::kSync) kill_all();
        continue;
      }
      if (respawns_ >= config_.max_respawns) {
        store_.request_stop();
        throw std::runtime_error(why + "; giving up after " + std::to_string(respawns_) + " respawns");
      }
      ++respawns_;
      log_(why + "; respawning (" + std::to_string(respawns_) + " of " + std::to_string(config_.max_respawns) + ")");
      if (config_.mode == WorkerMode::kSync) restart_round_without(k);
      spawn(k);
    }
  }

  // Before the replacement of worker k starts: the group abandons its round and the next
  // one starts from a survivor's state (k's own, in the store, when it is alone).
  void restart_round_without(int k) {
    const int leader = store_.sync_control().leader.load();
    shm::abort_sync_round(store_, leader == k ? (k + 1) % config_.workers : leader);
  }

  void check_heartbeats(bool stopping) {
    if (stopping) return;
    const std::int64_t now = shm::monotonic_ns();
    for (int k = 0; k < config_.workers; ++k) {
      if (pids_[k] <= 0) continue;
      const double silent_s = static_cast<double>(now - store_.slot(k).heartbeat_ns.load()) * 1e-9;
      if (silent_s > config_.heartbeat_timeout_s) {
        log_("worker " + std::to_string(k) + " sent no heartbeat for " + std::to_string(static_cast<int>(silent_s)) + " s; killing it");
        ::kill(pids_[k], SIGKILL);
      }
    }
  }

  void kill_all() {
    for (pid_t& pid : pids_) {
      if (pid <= 0) continue;
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
      pid = 0;
    }
  }

  UpdateReport report_of(const shm::MetricsRecord& m) {
    UpdateReport r;
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    r.counters = {m.env_steps, m.updates, 0, state_.counters.wall_s + elapsed};
    r.mean_return = m.mean_return;
    r.mean_episode_s = m.mean_episode_s;
    r.trpo.kl = m.kl;
    r.trpo.entropy = m.entropy;
    r.value_loss = m.value_loss;
    r.batch_steps = static_cast<std::int64_t>(m.batch_steps);
    r.steps_per_s = static_cast<double>(m.env_steps - steps_at_start_) / std::max(elapsed, 1e-9);  // all workers
    return r;
  }

  // θ, φ, normaliser and counters as they are in shared memory now. In sync mode the copy is
  // retried until no publish overlapped it (async mode never publishes: HOGWILD adds land
  // whenever they land); nullopt if the publisher died halfway (the next round republishes).
  std::optional<policy::Checkpoint> snapshot() {
    policy::Checkpoint c = state_;
    const std::atomic<std::uint64_t>& sequence = store_.sync_control().publish_sequence;
    for (int attempt = 0;; ++attempt) {
      const std::uint64_t before = sequence.load(std::memory_order_acquire);
      store_.read_theta(c.theta);
      store_.read_phi(c.phi);
      load_statistics(store_, c.normalizer);
      std::atomic_thread_fence(std::memory_order_acquire);
      if (before % 2 == 0 && sequence.load(std::memory_order_relaxed) == before) break;
      if (attempt == 100) {
        log_("skipped a checkpoint: the parameters were being published by a worker that did not finish");
        return std::nullopt;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    c.counters.env_steps = store_.env_steps().load();
    c.counters.updates = store_.updates().load();
    c.counters.wall_s = state_.counters.wall_s + std::chrono::duration<double>(Clock::now() - start_).count();
    return c;
  }

  const WorkerJobConfig& config_;
  const policy::Checkpoint state_;
  const shm::StoreLayout layout_;
  const std::string job_id_;
  shm::ParameterStore store_;
  const std::filesystem::path out_dir_;
  const LogLine& log_;
  std::vector<pid_t> pids_;
  const pid_t runner_pid_;
  int respawns_ = 0;
  std::int64_t steps_at_start_ = 0;
  const Clock::time_point start_;
};

}  // namespace

RunResult run_worker_training(const WorkerJobConfig& config, std::optional<policy::Checkpoint> resume,
                             const std::filesystem::path& out_dir, RunSignals& signals,
                             const std::function<void(const UpdateReport&)>& on_update, const LogLine& log) {
  if (config.workers < 1 || config.workers > shm::kMaxWorkers)
    throw std::invalid_argument("workers must be in [1, " + std::to_string(shm::kMaxWorkers) + "]");
  config.trainer.validate();
  std::filesystem::create_directories(out_dir);
  Supervisor supervisor(config, initial_state(config.trainer, std::move(resume)), out_dir, log);
  return supervisor.run(signals, on_update);
}

}  // namespace quadcrl::workers
