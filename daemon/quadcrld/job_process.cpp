#include "daemon/quadcrld/job_process.hpp"

#include <fcntl.h>
#include <linux/close_range.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "policy/checkpoint.hpp"
#include "policy/io/atomic_file.hpp"

namespace quadcrl::daemon {

namespace {

workers::RunSignals g_signals;

// Told to stop, the job has the spec's stop_timeout to do so: past it, the alarm ends the
// process, whatever user code (a plugin's step() that never returns) holds it, and says why.
// Its workers die with it (PR_SET_PDEATHSIG). Set before the handlers are installed.
unsigned g_stop_timeout_s = 120;
char g_overdue_reason[256];
std::size_t g_overdue_size = 0;

extern "C" void on_stop(int) {
  g_signals.stop.store(true);
  if (const unsigned left = ::alarm(g_stop_timeout_s); left != 0) ::alarm(left);  // a second request does not extend the first
}
extern "C" void on_checkpoint(int) { g_signals.checkpoint_now.store(true); }
extern "C" void on_overdue(int) {
  [[maybe_unused]] ssize_t n = ::write(kReportFd, g_overdue_reason, g_overdue_size);
  n = ::write(STDOUT_FILENO, g_overdue_reason, g_overdue_size);
  ::_exit(kRunnerOverdue);
}

// A serial job's heartbeat: a finished update restarts a timer of the spec's
// heartbeat_timeout; past it the process ends itself saying why (its user code is stuck in a
// step() or reset() that never returns), unless it was told to stop — the stop alarm rules
// then. A POSIX timer of its own signal: the stop's alarm() stays untouched. (A sync or async
// job's workers have their heartbeats in the segment, watched by their runner.)
timer_t g_heartbeat;
char g_stuck_reason[256];
std::size_t g_stuck_size = 0;
itimerspec g_heartbeat_period{};

extern "C" void on_stuck(int) {
  if (g_signals.stop.load()) return;
  [[maybe_unused]] ssize_t n = ::write(kReportFd, g_stuck_reason, g_stuck_size);
  n = ::write(STDOUT_FILENO, g_stuck_reason, g_stuck_size);
  ::_exit(kRunnerOverdue);
}

void start_heartbeat(double seconds) {
  const int n = std::snprintf(g_stuck_reason, sizeof g_stuck_reason,
                              "the job finished no update for %.0f s (heartbeat_timeout): stuck in code that does not "
                              "return, such as a plugin's step()?\n",
                              seconds);
  g_stuck_size = n > 0 ? std::min(static_cast<std::size_t>(n), sizeof g_stuck_reason - 1) : 0;
  struct sigaction action {};
  sigemptyset(&action.sa_mask);
  action.sa_handler = on_stuck;
  sigaction(SIGRTMIN, &action, nullptr);
  sigevent event{};
  event.sigev_notify = SIGEV_SIGNAL;
  event.sigev_signo = SIGRTMIN;
  if (::timer_create(CLOCK_MONOTONIC, &event, &g_heartbeat) != 0)
    throw std::runtime_error(std::string("timer_create: ") + std::strerror(errno));
  g_heartbeat_period.it_value.tv_sec = static_cast<time_t>(std::ceil(seconds));
  ::timer_settime(g_heartbeat, 0, &g_heartbeat_period, nullptr);
}

void beat() { ::timer_settime(g_heartbeat, 0, &g_heartbeat_period, nullptr); }

void stop_heartbeat() {
  const itimerspec disarmed{};
  ::timer_settime(g_heartbeat, 0, &disarmed, nullptr);
}

void set_stop_timeout(double seconds) {
  g_stop_timeout_s = static_cast<unsigned>(std::ceil(seconds));
  const int n = std::snprintf(g_overdue_reason, sizeof g_overdue_reason,
                              "the job did not stop within %u s (stop_timeout) of being told to: stuck in code that does "
                              "not return, such as a plugin's step()?\n",
                              g_stop_timeout_s);
  g_overdue_size = n > 0 ? std::min(static_cast<std::size_t>(n), sizeof g_overdue_reason - 1) : 0;
}

// The daemon forks with SIGTERM, SIGUSR1 and others blocked: the handlers are in place
// before they are unblocked, so a signal sent right after the fork is not lost or fatal.
void install_handlers() {
  struct sigaction action {};
  sigemptyset(&action.sa_mask);
  action.sa_handler = on_stop;
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  action.sa_handler = on_checkpoint;
  sigaction(SIGUSR1, &action, nullptr);
  action.sa_handler = on_overdue;
  sigaction(SIGALRM, &action, nullptr);
  signal(SIGHUP, SIG_IGN);
  signal(SIGPIPE, SIG_IGN);
  signal(SIGCHLD, SIG_DFL);
  sigset_t all;
  sigfillset(&all);
  sigprocmask(SIG_UNBLOCK, &all, nullptr);
}

// Nothing of the daemon's stays open but the report pipe.
void close_daemon_descriptors() { ::close_range(kReportFd + 1, ~0U, 0); }

[[noreturn]] void fail_before_the_log(const std::string& reason) {
  [[maybe_unused]] const ssize_t n = ::write(kReportFd, reason.data(), reason.size());
  ::_exit(kRunnerFailed);
}

// Becomes the job's owner for good, in its folder: the folder is the owner's (the daemon
// handed it over), the state directory above it is not open to them, so the job reaches its
// files relative to its working directory, and everything it opens — the plugin, the model,
// the checkpoint to resume from — it opens as the owner.
void become_owner(const Credentials& owner, const std::filesystem::path& dir) {
  if (::chdir(dir.c_str()) != 0) fail_before_the_log("cannot enter the job folder " + dir.string() + ": " + std::strerror(errno));
  if (const int e = drop_to(owner); e != 0)
    fail_before_the_log("cannot switch to the job's owner (uid " + std::to_string(owner.uid) + "): " + std::strerror(e));
}

// stdout and stderr into DIR/log.
void redirect_output(const std::filesystem::path& dir) {
  const int log = ::open((dir / "log").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0640);
  const int null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (log < 0 || null < 0) ::_exit(kRunnerFailed);
  ::dup2(null, 0);
  ::dup2(log, 1);
  ::dup2(log, 2);
  setvbuf(stdout, nullptr, _IOLBF, 0);
}

// Resumes from the folder's checkpoint if the job already made one (a daemon restart).
workers::JobSpec spec_for_this_start(workers::JobSpec spec, const std::filesystem::path& dir) {
  const std::filesystem::path checkpoint = dir / "checkpoint.qcrl";
  if (!std::filesystem::exists(checkpoint)) return spec;
  const policy::Checkpoint c = policy::load_checkpoint(checkpoint);
  std::printf("resuming from %s: %lld updates, %lld env steps, theta crc32 %08x\n", checkpoint.c_str(),
              static_cast<long long>(c.counters.updates), static_cast<long long>(c.counters.env_steps),
              policy::parameters_crc(c.theta));
  spec.resume = checkpoint.string();
  return spec;
}

void print_result(const workers::RunResult& r) {
  std::printf("%s after %lld env steps, %lld updates, %.1f s; last mean return %.4f\n", r.stopped ? "stopped" : "finished",
              static_cast<long long>(r.counters.env_steps), static_cast<long long>(r.counters.updates), r.counters.wall_s,
              r.last_mean_return);
}

int run_locally(const workers::JobSpec& spec, const std::filesystem::path& dir, const std::string& run_id) {
  const bool serial = spec.mode == "serial";
  if (serial) start_heartbeat(spec.heartbeat_timeout);
  workers::JobCallbacks callbacks{nullptr, [](const std::string& line) { std::printf("%s\n", line.c_str()); }};
  if (serial) callbacks.on_update = [](const workers::UpdateReport&) { beat(); };
  const workers::RunResult r = workers::run_training_job(spec, dir, g_signals, callbacks, run_id);
  if (serial) stop_heartbeat();  // what follows the run is no update's to time
  print_result(r);
  return r.stopped ? kRunnerStopped : kRunnerFinished;
}

// mpirun as this process's child: it dies with us (PDEATHSIG; mpirun ends its ranks on
// SIGTERM), with the default signal dispositions and without the report pipe.
pid_t start_mpirun(const std::vector<std::string>& command) {
  std::fflush(stdout);
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);
  for (int s : {SIGTERM, SIGINT, SIGUSR1, SIGUSR2, SIGHUP, SIGPIPE}) signal(s, SIG_DFL);
  ::close(kReportFd);
  workers::exec_command(command);
  std::printf("error: cannot run %s: %s\n", command.front().c_str(), std::strerror(errno));
  std::fflush(stdout);
  ::_exit(127);
}

// Waits for mpirun, forwarding a stop and checkpoint requests as the signals its ranks take
// for them (daemon/client/train_command.cpp). The stop goes again every second: one that
// reached mpirun before it could forward signals would be lost. Returns mpirun's wait status.
int supervise(pid_t mpirun) {
  constexpr int kTicksPerStop = 50;  // of 20 ms
  for (int tick = 0, stop_sent = -kTicksPerStop;; ++tick) {
    int status = 0;
    const pid_t done = ::waitpid(mpirun, &status, WNOHANG);
    if (done == mpirun) return status;
    if (done < 0 && errno != EINTR) throw std::runtime_error(std::string("waitpid on mpirun: ") + std::strerror(errno));
    if (g_signals.stop.load() && tick - stop_sent >= kTicksPerStop) {
      ::kill(mpirun, SIGUSR2);
      stop_sent = tick;
    }
    if (g_signals.checkpoint_now.exchange(false)) ::kill(mpirun, SIGUSR1);
    ::usleep(20'000);
  }
}

// mpirun exits with 128 + the signal of a rank that was killed.
bool rank_was_killed(int status) { return WIFEXITED(status) && WEXITSTATUS(status) > 128; }

// Why mpirun failed, from what it and the ranks wrote to the log since `offset`: mpirun's
// notice of the rank that was killed — the others' errors then follow from it (their workers
// get mpirun's SIGTERM too) — else a rank's own error (train_command's "…; ending every
// rank"), else its exit code.
std::string mpirun_failure(const std::filesystem::path& log, std::streamoff offset, int status) {
  std::ifstream in(log);
  in.seekg(offset);
  std::string rank_error, notice;
  for (std::string line; std::getline(in, line);) {
    if (rank_error.empty() && line.find("; ending every rank") != std::string::npos) rank_error = line;
    if (notice.empty() && line.find("exited on signal") != std::string::npos) notice = line;
    if (notice.empty() && line.starts_with("error: ")) notice = line.substr(7);
  }
  const std::string code = WIFEXITED(status) ? "mpirun exited with code " + std::to_string(WEXITSTATUS(status))
                                             : "mpirun was killed by signal " + std::to_string(WTERMSIG(status));
  const std::string& first = rank_was_killed(status) ? notice : rank_error;
  const std::string& second = rank_was_killed(status) ? rank_error : notice;
  const std::string why = !first.empty() ? first : !second.empty() ? second : "no rank said why (see the job's log)";
  return code + ": " + why;
}

// A job on several hosts (the header says how).
int run_on_hosts(const workers::JobSpec& spec, const std::filesystem::path& dir, const workers::MpirunLauncher& launcher) {
  const std::vector<std::string> hosts = workers::rank_hosts(spec);
  const std::filesystem::path folder = std::filesystem::absolute(dir);
  workers::JobSpec ranks = workers::rank_spec(spec);
  if (!ranks.resume.empty()) ranks.resume = std::filesystem::absolute(ranks.resume).lexically_normal();
  const std::filesystem::path spec_file = folder / "mpi-spec.json", result_file = folder / "result.json";
  policy::write_file_atomically(spec_file, workers::to_json(ranks).dump(1) + "\n");
  std::filesystem::remove(result_file);
  const std::vector<std::string> command = workers::mpirun_command(launcher, hosts, spec_file, folder, result_file);
  std::string shown;
  for (const std::string& a : command) shown += (shown.empty() ? "" : " ") + a;
  std::printf("on %zu hosts: %s\n", hosts.size(), shown.c_str());
  std::fflush(stdout);
  const std::streamoff log_offset = static_cast<std::streamoff>(std::filesystem::file_size(dir / "log"));
  const int status = supervise(start_mpirun(command));
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
    const workers::RunResult r = workers::read_run_result(result_file);
    print_result(r);
    return r.stopped ? kRunnerStopped : kRunnerFinished;
  }
  const std::string reason = mpirun_failure(dir / "log", log_offset, status);
  std::printf("error: %s\n", reason.c_str());
  [[maybe_unused]] const ssize_t n = ::write(kReportFd, reason.data(), reason.size());
  return rank_was_killed(status) ? kRunnerRankDied : kRunnerFailed;  // a killed rank: a crash, restarted as one
}

}  // namespace

void run_job_process(pid_t daemon, const workers::JobSpec& job_spec, const std::filesystem::path& job_dir,
                     const std::string& run_id, const Credentials& owner, const workers::MpirunLauncher& mpirun) {
  close_daemon_descriptors();
  ::setpgid(0, 0);  // a group of its own with its workers, which the daemon can kill whole
  set_stop_timeout(job_spec.stop_timeout);
  std::filesystem::path dir = job_dir;
  if (switches_to(owner)) {
    become_owner(owner, job_dir);
    dir = ".";
  }
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);                  // after the switch: a change of credentials clears it
  if (::getppid() != daemon) ::_exit(kRunnerStopped);  // the daemon died before the prctl
  install_handlers();
  redirect_output(dir);
  int code = kRunnerFailed;
  try {
    const workers::JobSpec spec = spec_for_this_start(job_spec, dir);
    const bool on_hosts = !spec.hosts.empty() || !spec.hostfile.empty();
    code = on_hosts ? run_on_hosts(spec, dir, mpirun) : run_locally(spec, dir, run_id);
  } catch (const std::exception& e) {
    std::printf("error: %s\n", e.what());
    const std::string reason = std::string(e.what()).substr(0, 4000);
    [[maybe_unused]] const ssize_t n = ::write(kReportFd, reason.data(), reason.size());
  }
  std::fflush(stdout);
  ::_exit(code);
}

}  // namespace quadcrl::daemon
