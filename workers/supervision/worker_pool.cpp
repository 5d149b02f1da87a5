#include "workers/supervision/worker_pool.hpp"

#include <signal.h>
#include <sys/wait.h>

#include <sstream>
#include <stdexcept>
#include <string>

#include "core/clock.hpp"
#include "shm/sync_group.hpp"
#include "workers/supervision/child_process.hpp"

namespace quadcrl::workers {

namespace {

std::string seconds_text(double s) {
  std::ostringstream out;
  out << s;
  return out.str();
}

}  // namespace

RespawnBudget::RespawnBudget(int max_respawns, double window_s)
    : max_respawns_(max_respawns), window_s_(window_s), window_ns_(static_cast<std::int64_t>(window_s * 1e9)) {}

bool RespawnBudget::take(std::int64_t now_ns) {
  while (!times_.empty() && now_ns - times_.front() >= window_ns_) times_.pop_front();
  if (static_cast<int>(times_.size()) >= max_respawns_) return false;
  times_.push_back(now_ns);
  return true;
}

std::string RespawnBudget::taken_text() const {
  // Not "(" + std::to_string(…): GCC 12 warns falsely (-Wrestrict) on a literal plus a temporary.
  return std::string("(").append(std::to_string(in_window())) + " of " + std::to_string(max_respawns_) + " in the last " +
         seconds_text(window_s_) + " s)";
}

std::string RespawnBudget::exhausted_text(const std::string& what) const {
  return std::to_string(max_respawns_) + " " + what + " in the last " + seconds_text(window_s_) +
         " s already (max_respawns per respawn_window)";
}

WorkerPool::WorkerPool(const WorkerPoolConfig& config, shm::ParameterStore& store, std::function<int(int)> run_worker,
                       const LogLine& log)
    : config_(config),
      store_(store),
      run_worker_(std::move(run_worker)),
      log_(log),
      pids_(config.workers, 0),
      silent_(config.workers, 0),
      respawns_(config.max_respawns, config.respawn_window_s) {}

WorkerPool::~WorkerPool() { kill_all(); }

void WorkerPool::spawn_all() {
  for (int k = 0; k < config_.workers; ++k) spawn(k);
}

void WorkerPool::spawn(int k) {
  store_.slot(k).heartbeat_ns.store(monotonic_ns());
  silent_[k] = 0;
  pids_[k] = fork_child([this, k] { return run_worker_(k); }, "worker " + std::to_string(k));
}

int WorkerPool::running() const {
  int n = 0;
  for (pid_t p : pids_) n += p > 0;
  return n;
}

void WorkerPool::reap(bool stopping) {
  for (int k = 0; k < config_.workers; ++k) {
    int status = 0;
    const pid_t pid = pids_[k];
    if (pid <= 0 || ::waitpid(pid, &status, WNOHANG) != pid) continue;
    pids_[k] = 0;
    on_exit(k, pid, status, stopping);
  }
}

void WorkerPool::on_exit(int k, pid_t pid, int status, bool stopping) {
  const bool clean = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (clean && (stopping || store_.stop_requested() || store_.env_steps().load() >= config_.max_steps)) return;
  std::string why =
      "worker " + std::to_string(k) + " (pid " + std::to_string(pid) + ") " +
      (silent_[k] ? "killed: it finished no update for " + std::to_string(static_cast<long long>(config_.heartbeat_timeout_s)) +
                        " s (heartbeat_timeout), stuck in code that does not return?"
                  : describe_exit(status));
  const shm::WorkerSlot& slot = store_.slot(k);
  if (slot.state.load() == shm::WorkerState::kFailed) why += ": " + std::string(slot.last_error);
  if (stopping) {
    log_(why.append(" while the job stops"));
    // The rest of a sync group would wait for it at the next barrier.
    if (config_.sync_group) kill_all();
    return;
  }
  if (!respawns_.take(config_.respawn_clock())) {
    store_.request_stop();
    throw std::runtime_error(why + "; giving up: " + respawns_.exhausted_text("respawns"));
  }
  log_(why + "; respawning " + respawns_.taken_text());
  if (config_.sync_group) restart_round_without(k);
  spawn(k);
}

// Before the replacement of worker k starts: the group abandons its round and the next
// one starts from a survivor's state (k's own, in the store, when it is alone).
void WorkerPool::restart_round_without(int k) {
  const int leader = store_.sync_control().leader.load();
  shm::abort_sync_round(store_, leader == k ? (k + 1) % config_.workers : leader);
}

void WorkerPool::check_heartbeats(bool stopping) {
  if (stopping) return;
  const std::int64_t now = monotonic_ns();
  for (int k = 0; k < config_.workers; ++k) {
    if (pids_[k] <= 0) continue;
    const double silent_s = static_cast<double>(now - store_.slot(k).heartbeat_ns.load()) * 1e-9;
    if (silent_s > config_.heartbeat_timeout_s) {
      log_("worker " + std::to_string(k) + " sent no heartbeat for " + std::to_string(static_cast<int>(silent_s)) +
           " s; killing it");
      silent_[k] = 1;
      ::kill(pids_[k], SIGKILL);
    }
  }
}

void WorkerPool::kill_all() {
  for (pid_t& pid : pids_) {
    if (pid <= 0) continue;
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    pid = 0;
  }
}

}  // namespace quadcrl::workers
