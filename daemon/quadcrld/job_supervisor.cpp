#include "daemon/quadcrld/job_supervisor.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

// glibc 2.36 declares these without C linkage.
extern "C" {
#include <sys/pidfd.h>
}

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <thread>

#include "core/clock.hpp"
#include "core/process_identity.hpp"
#include "daemon/common/json_lines.hpp"
#include "daemon/common/service_manager.hpp"
#include "daemon/quadcrld/job_files.hpp"
#include "daemon/quadcrld/job_process.hpp"
#include "daemon/quadcrld/job_segments.hpp"
#include "shm/parameter_store.hpp"
#include "workers/supervision/job_runner.hpp"
#include "workers/training/metrics_rows.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::size_t kMaxMetricsBytesPerTick = 1 << 20;
// Past a job's stop_timeout it ends itself (job_process.hpp); this much later the daemon kills
// its process group, should it not have (SIGALRM blocked by user code).
constexpr double kKillMarginS = 10.0;

}  // namespace

// A job process: this daemon's child (reaped by waitpid), or one a previous daemon left,
// adopted (watched through its pidfd). Told to stop, it is killed past `kill_at_s`.
struct JobSupervisor::RunningJob {
  pid_t pid = 0;
  std::string store;     // its shared-memory store (job_segments.hpp); empty when adopted
  int report_fd = -1;    // the read end of the job process's report pipe; -1 when adopted
  int pidfd = -1;        // adopted only
  double started_s = 0;  // monotonic_s() at its start (this daemon's children)
  double kill_at_s = 0;  // once told to stop: monotonic_s() past which its process group is killed
  std::uintmax_t metrics_offset = 0;
  bool interrupt = false;    // stop it and resume it later (daemon shutdown)
  bool out_of_time = false;  // told to stop when its max_seconds (and stop_timeout) ran out
  bool killed = false;       // killed for not stopping in time

  ~RunningJob() {
    for (int fd : {report_fd, pidfd})
      if (fd >= 0) ::close(fd);
  }
  bool adopted() const { return pidfd >= 0; }
  void signal(int number) const {
    if (adopted())
      ::pidfd_send_signal(pidfd, number, nullptr, 0);  // never another process that took the pid
    else
      ::kill(pid, number);
  }
  // SIGTERM, and the deadline past which the group dies.
  void tell_to_stop(const workers::JobSpec& spec) {
    signal(SIGTERM);
    if (kill_at_s == 0) kill_at_s = monotonic_s() + spec.stop_timeout + kKillMarginS;
  }
  // The job process and its workers: the group it leads. Adopted, only while the pidfd says
  // the leader lives (the group's id is then its own).
  void kill_group() {
    killed = true;
    if (!adopted() || ::pidfd_send_signal(pidfd, 0, nullptr, 0) == 0) ::kill(-pid, SIGKILL);
    signal(SIGKILL);  // the leader itself: one a daemon before process groups started leads none
  }
};

JobSupervisor::JobSupervisor(const std::filesystem::path& state_dir, JobRecorder& recorder, Log& log, Notify notify)
    : state_dir_(state_dir),
      recorder_(recorder),
      log_(log),
      notify_(std::move(notify)),
      last_checkpoint_request_(monotonic_s()) {}

JobSupervisor::~JobSupervisor() = default;

int JobSupervisor::workers_of(const workers::JobSpec& s) { return (s.mode == "serial" ? 1 : s.workers) * s.rollout_threads; }

std::filesystem::path JobSupervisor::job_dir(const JobRecord& job) const { return state_dir_ / "jobs" / job.id; }

int JobSupervisor::workers_in_use() const {
  int workers = 0;
  for (const auto& [id, r] : running_) workers += workers_of(recorder_.table().find(id)->spec);
  return workers;
}

void JobSupervisor::adopt_previous() {
  for (JobRecord& j : recorder_.table().jobs()) {
    if (j.state != JobState::kRunning) continue;
    const int pidfd = j.runner_pid > 0 ? ::pidfd_open(j.runner_pid, 0) : -1;
    // The start time read after the pidfd was opened: the pidfd names the process checked.
    if (pidfd >= 0 && process_alive(j.runner_pid, j.runner_start_ticks)) {
      auto running = std::make_unique<RunningJob>();
      running->pid = j.runner_pid;
      running->pidfd = pidfd;
      running->tell_to_stop(j.spec);
      running_[j.id] = std::move(running);
      log_.info("job " + j.id + ": the previous daemon's process " + std::to_string(j.runner_pid) +
                " is still stopping; the job resumes once it has");
      continue;
    }
    if (pidfd >= 0) ::close(pidfd);
    finish_adopted(j);
  }
  if (adopting())
    segments_pending_ = true;
  else
    for (const std::string& segment : remove_segments_of_dead_daemons())
      log_.warning("removed /dev/shm/" + segment + ": left by a job process of a daemon that is gone");
}

bool JobSupervisor::adopting() const {
  return std::any_of(running_.begin(), running_.end(), [](const auto& r) { return r.second->adopted(); });
}

// The save that would have said how the job ended failed, or never came: its log says.
void JobSupervisor::finish_adopted(JobRecord& j) {
  running_.erase(j.id);
  j.runner_pid = 0;
  j.runner_start_ticks = 0;
  if (j.cancel_requested) {
    j.state = JobState::kCancelled;
  } else if (finished_by_its_log(job_dir(j))) {
    j.state = JobState::kDone;
    log_.info("job " + j.id + " finished before the previous daemon could record it; it is done");
  } else {
    j.state = JobState::kQueued;
    log_.info("job " + j.id + " was running when the previous daemon stopped; it resumes from its last checkpoint");
  }
  record_change(j);
  if (segments_pending_ && !adopting()) {
    segments_pending_ = false;
    for (const std::string& segment : remove_segments_of_dead_daemons())
      log_.warning("removed /dev/shm/" + segment + ": left by a job process of a daemon that is gone");
  }
}

void JobSupervisor::add_poll_fds(std::vector<pollfd>& fds) const {
  for (const auto& [id, r] : running_)
    if (r->adopted()) fds.push_back({r->pidfd, POLLIN, 0});
}

void JobSupervisor::handle(std::span<const pollfd> fds) {
  for (const pollfd& p : fds) {
    if (!p.revents) continue;
    const auto it = std::find_if(running_.begin(), running_.end(), [&](const auto& r) { return r.second->pidfd == p.fd; });
    if (it != running_.end()) finish_adopted(*recorder_.table().find(it->first));
  }
}

void JobSupervisor::start_queued(bool hold) {
  if (hold) return;
  int workers = workers_in_use();
  for (JobRecord& j : recorder_.table().jobs()) {
    if (j.state != JobState::kQueued || !recorder_.recorded(j.id)) continue;
    if (workers_of(j.spec) > limits_.max_workers) {
      // Queued under a larger --max-workers (a reload, a restart): it would never start,
      // and the queue waits for its head.
      j.state = JobState::kFailed;
      j.error = "needs " + std::to_string(workers_of(j.spec)) +
                " workers (worker processes × rollout_threads), more than "
                "this daemon's " +
                std::to_string(limits_.max_workers) + " since it was queued";
      record_change(j);
      continue;
    }
    if (running() >= limits_.max_jobs || workers + workers_of(j.spec) > limits_.max_workers) return;
    start(j);
    workers += workers_of(j.spec);
  }
}

void JobSupervisor::start(JobRecord& job) {
  const std::filesystem::path dir = job_dir(job);
  std::filesystem::create_directories(dir);
  // The job process runs as the owner and writes its folder: the folder (0750) becomes theirs,
  // the state directory above it stays the daemon's. The daemon reads only metrics.csv there.
  if (switches_to(job.owner) && ::chown(dir.c_str(), job.owner.uid, job.owner.gid) != 0) {
    log_.error("job " + job.id + ": cannot hand its folder over to uid " + std::to_string(job.owner.uid) + ": " +
               std::strerror(errno) + "; it stays queued");
    return;
  }
  const std::string run_id = job_store_name(job.id, job.starts + 1);
  int report[2];
  if (::pipe2(report, O_CLOEXEC | O_NONBLOCK) != 0) {
    log_.error("job " + job.id + ": pipe failed: " + std::strerror(errno) + "; it stays queued");
    return;
  }
  const pid_t daemon = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    log_.error("job " + job.id + ": fork failed: " + std::strerror(errno) + "; it stays queued");
    ::close(report[0]);
    ::close(report[1]);
    return;
  }
  if (pid == 0) {
    ::dup2(report[1], kReportFd);  // dup2 clears FD_CLOEXEC
    run_job_process(daemon, job.spec, dir, run_id, job.owner, mpirun_launcher());
  }
  ::close(report[1]);
  ::setpgid(pid, pid);  // as the child does: whichever runs first
  auto running = std::make_unique<RunningJob>();
  running->pid = pid;
  running->started_s = monotonic_s();
  running->store = run_id;
  running->report_fd = report[0];
  running_[job.id] = std::move(running);
  job.state = JobState::kRunning;
  job.runner_pid = pid;
  job.runner_start_ticks = process_start_ticks(pid);
  job.started_unix = wall_clock_s();
  ++job.starts;
  job.error.clear();
  recorder_.changed(job);
  log_.info("job " + job.id + " started (process " + std::to_string(pid) + (job.starts > 1 ? ", resuming" : "") + ")");
  notify_service_manager("STATUS=" + std::to_string(running_.size()) + " jobs running");
}

workers::MpirunLauncher JobSupervisor::mpirun_launcher() const {
  workers::MpirunLauncher launcher;
  launcher.mpirun = limits_.mpirun;
  launcher.options = workers::split_options(limits_.mpirun_options);
  launcher.program = !limits_.quadcrl_program.empty() ? std::filesystem::path(limits_.quadcrl_program)
                                                      : std::filesystem::read_symlink("/proc/self/exe").parent_path() / "quadcrl";
  return launcher;
}

void JobSupervisor::reap() {
  int status = 0;
  for (pid_t pid; (pid = ::waitpid(-1, &status, WNOHANG)) > 0;)
    for (auto& [id, running] : running_)
      if (!running->adopted() && running->pid == pid) {
        finish(*recorder_.table().find(id), status);
        break;
      }
}

void JobSupervisor::finish(JobRecord& job, int status) {
  const std::unique_ptr<RunningJob> running = std::move(running_.at(job.id));
  running_.erase(job.id);
  follow_metrics(job, *running);
  char reason[4096];
  const ssize_t reason_size = ::read(running->report_fd, reason, sizeof reason);
  const std::string reason_text = reason_size > 0 ? std::string(reason, static_cast<std::size_t>(reason_size)) : "";
  // A job process that ends removes its segment; one killed leaves it (its workers die with it).
  if (shm::ParameterStore::remove(running->store))
    log_.warning("job " + job.id + ": removed /dev/shm/" + shm::ParameterStore::segment_name(running->store) +
                 ", left by its process");
  const bool exited = WIFEXITED(status);
  const int code = exited ? WEXITSTATUS(status) : -1;
  std::string refused_restart;
  // Finished, or stopped because its max_seconds ran out (unless it was cancelled too).
  const bool budget_spent =
      exited && (code == kRunnerFinished || (running->out_of_time && code == kRunnerStopped && !job.cancel_requested));
  if (budget_spent) {
    job.state = JobState::kDone;
  } else if (job.cancel_requested) {
    job.state = JobState::kCancelled;
  } else if (running->interrupt || (exited && code == kRunnerStopped) ||
             (!running->killed && crashed_and_restarts(job, status, reason_text, refused_restart))) {
    job.state = JobState::kQueued;  // resumes from its checkpoint
  } else {
    job.state = JobState::kFailed;
    job.error = !refused_restart.empty() ? refused_restart
                : !reason_text.empty()   ? reason_text
                : running->killed
                    ? "the job did not stop within " + std::to_string(static_cast<long long>(std::ceil(job.spec.stop_timeout))) +
                          " s (stop_timeout) of being told to, and was killed with its workers"
                : exited ? "the job process exited with code " + std::to_string(code) + " (see its log)"
                         : "the job process was killed by signal " + std::to_string(WTERMSIG(status));
  }
  job.runner_pid = 0;
  job.runner_start_ticks = 0;
  record_change(job);
}

void JobSupervisor::record_change(JobRecord& job) {
  if (is_final(job.state)) {
    job.finished_unix = wall_clock_s();
    restarts_.erase(job.id);
  }
  recorder_.changed(job);
  (job.state == JobState::kFailed ? log_.error("job " + job.id + " failed: " + job.error)
                                  : log_.info("job " + job.id + " " + to_string(job.state)));
  notify_(job, ok_line({{"event", is_final(job.state) ? "end" : "interrupted"},
                        {"job", job.id},
                        {"state", to_string(job.state)},
                        {"error", job.error},
                        {"env_steps", job.env_steps},
                        {"updates", job.updates},
                        {"mean_return", job.mean_return}}));
}

// A job process killed, or one whose rank on another host was (kRunnerRankDied): a crash,
// restarted from the checkpoint within the job's respawn budget.
bool JobSupervisor::crashed_and_restarts(const JobRecord& job, int status, const std::string& reason, std::string& refusal) {
  std::string why;
  if (WIFSIGNALED(status))
    why = "the job process was killed by signal " + std::to_string(WTERMSIG(status));
  else if (WIFEXITED(status) && WEXITSTATUS(status) == kRunnerRankDied)
    why = reason;
  else
    return false;
  auto [budget, _] = restarts_.try_emplace(job.id, job.spec.max_respawns, job.spec.respawn_window);
  const bool allowed = budget->second.take(monotonic_ns());
  if (allowed)
    log_.error("job " + job.id + ": " + why + "; restarting it from its checkpoint " + budget->second.taken_text());
  else
    refusal = why + "; giving up: " + budget->second.exhausted_text("restarts") +
              (std::filesystem::exists(job_dir(job) / "checkpoint.qcrl") ? "; its last checkpoint is kept"
                                                                         : "; it had made no checkpoint");
  return allowed;
}

void JobSupervisor::tick() {
  reap();  // a SIGCHLD may be merged with another
  const double now = monotonic_s();
  for (auto& [id, running] : running_) {
    JobRecord* j = recorder_.table().find(id);
    if (j) follow_metrics(*j, *running);
    if (running->kill_at_s > 0 && now > running->kill_at_s && !running->killed) {
      log_.error("job " + id + ": not stopped within its stop_timeout; killing its processes");
      running->kill_group();
    }
    // A job stops itself at its max_seconds; one that has not, stop_timeout later, is told to.
    if (j && !running->adopted() && j->spec.max_seconds > 0 && !running->out_of_time &&
        now - running->started_s > j->spec.max_seconds + j->spec.stop_timeout) {
      log_.warning("job " + id + ": still running past its max_seconds; telling it to stop");
      running->out_of_time = true;
      running->tell_to_stop(j->spec);
    }
  }
  if (limits_.checkpoint_seconds > 0 && now - last_checkpoint_request_ >= limits_.checkpoint_seconds) {
    for (auto& [id, running] : running_) running->signal(SIGUSR1);
    last_checkpoint_request_ = now;
  }
}

void JobSupervisor::follow_metrics(JobRecord& job, RunningJob& running) {
  const OwnedFd file = open_job_file(job_dir(job) / "metrics.csv");
  if (file.get() < 0) return;
  const std::string text = read_at(file, running.metrics_offset, kMaxMetricsBytesPerTick);  // the rest at the next tick
  for (std::size_t start = 0, end; (end = text.find('\n', start)) != std::string::npos; start = end + 1) {  // complete lines only
    running.metrics_offset += end + 1 - start;
    const std::optional<workers::MetricsRow> row = workers::parse_metrics_row(std::string_view(text).substr(start, end - start));
    if (!row) continue;  // the header
    job.wall_s = row->wall_s;
    job.env_steps = row->env_steps;
    job.updates = row->updates;
    job.mean_return = row->mean_return;
    job.steps_per_s = row->steps_per_s;
    nlohmann::json event = progress_of(job);
    event["event"] = "progress";
    event["kl"] = row->kl;  // the update's own figures, which status does not keep
    event["entropy"] = row->entropy;
    event["value_loss"] = row->value_loss;
    notify_(job, ok_line(event));
  }
}

void JobSupervisor::cancel(JobRecord& job) {
  if (job.state == JobState::kQueued) {
    job.state = JobState::kCancelled;
    record_change(job);
    return;
  }
  job.cancel_requested = true;
  recorder_.changed(job);
  running_.at(job.id)->tell_to_stop(job.spec);
  log_.info("job " + job.id + " cancelled; its process checkpoints and stops");
}

void JobSupervisor::request_checkpoint(const JobRecord& job) { running_.at(job.id)->signal(SIGUSR1); }

void JobSupervisor::stop_all() {
  for (auto& [id, r] : running_) {
    r->interrupt = true;
    r->tell_to_stop(recorder_.table().find(id)->spec);
  }
  while (!running_.empty()) {
    reap();
    std::vector<pollfd> adopted;
    add_poll_fds(adopted);
    ::poll(adopted.data(), adopted.size(), 0);
    handle(adopted);
    for (auto& [id, r] : running_)
      if (monotonic_s() > r->kill_at_s && !r->killed) r->kill_group();
    if (!running_.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

}  // namespace quadcrl::daemon
