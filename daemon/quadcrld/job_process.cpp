#include "daemon/quadcrld/job_process.hpp"

#include <fcntl.h>
#include <linux/close_range.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>

#include "policy/checkpoint.hpp"

namespace quadcrl::daemon {

namespace {

workers::RunSignals g_signals;

extern "C" void on_stop(int) { g_signals.stop.store(true); }
extern "C" void on_checkpoint(int) { g_signals.checkpoint_now.store(true); }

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

}  // namespace

void run_job_process(pid_t daemon, const workers::JobSpec& job_spec, const std::filesystem::path& job_dir, const std::string& run_id,
                     const Credentials& owner) {
  close_daemon_descriptors();
  std::filesystem::path dir = job_dir;
  if (switches_to(owner)) {
    become_owner(owner, job_dir);
    dir = ".";
  }
  ::prctl(PR_SET_PDEATHSIG, SIGTERM);  // after the switch: a change of credentials clears it
  if (::getppid() != daemon) ::_exit(kRunnerStopped);  // the daemon died before the prctl
  install_handlers();
  redirect_output(dir);
  int code = kRunnerFailed;
  try {
    const workers::JobSpec spec = spec_for_this_start(job_spec, dir);
    const workers::JobCallbacks callbacks{nullptr, [](const std::string& line) { std::printf("%s\n", line.c_str()); }};
    const workers::RunResult r = workers::run_training_job(spec, dir, g_signals, callbacks, run_id);
    std::printf("%s after %lld env steps, %lld updates, %.1f s; last mean return %.4f\n", r.stopped ? "stopped" : "finished",
                static_cast<long long>(r.counters.env_steps), static_cast<long long>(r.counters.updates), r.counters.wall_s,
                r.last_mean_return);
    code = r.stopped ? kRunnerStopped : kRunnerFinished;
  } catch (const std::exception& e) {
    std::printf("error: %s\n", e.what());
    const std::string reason = std::string(e.what()).substr(0, 4000);
    [[maybe_unused]] const ssize_t n = ::write(kReportFd, reason.data(), reason.size());
  }
  std::fflush(stdout);
  ::_exit(code);
}

}  // namespace quadcrl::daemon
