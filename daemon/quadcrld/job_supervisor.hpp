// The jobs quadcrld runs: starts queued jobs as job processes (daemon/quadcrld/job_process.hpp)
// within its limits, reaps them and turns their exits into job states (a crash restarts from
// the checkpoint within the job's respawn budget), follows their metrics.csv for status and
// watchers, and asks them for checkpoints.
//
// A daemon that starts while a previous one's job process still runs (it got SIGTERM when
// that daemon died) adopts it instead of waiting: the job stays running, its process is
// watched through a pidfd (it is not this daemon's child), and once it has stopped the job is
// done (its log says it finished) or queued to resume; past kStopTimeoutS it is killed.
//
// Nothing here waits for a process, except stop_all() for a daemon on its way out. Not
// thread-safe: the daemon's loop owns the supervisor.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "daemon/common/log.hpp"
#include "daemon/quadcrld/job_recorder.hpp"
#include "workers/jobs/hosts.hpp"
#include "workers/supervision/worker_pool.hpp"

namespace quadcrl::daemon {

struct SupervisorLimits {
  int max_jobs = 1;                                                // running at once
  int max_workers = 1;                                             // worker processes × rollout threads over all running jobs
  double checkpoint_seconds = 300.0;                               // ask running jobs for a checkpoint this often (0: never)
  std::string mpirun = "mpirun", mpirun_options, quadcrl_program;  // jobs that name hosts
};

class JobSupervisor {
 public:
  // Tells a job's watchers a line (an event of it).
  using Notify = std::function<void(const JobRecord& job, const std::string& line)>;

  JobSupervisor(const std::filesystem::path& state_dir, JobRecorder& recorder, Log& log, Notify notify);
  ~JobSupervisor();
  JobSupervisor(const JobSupervisor&) = delete;
  JobSupervisor& operator=(const JobSupervisor&) = delete;

  void set_limits(const SupervisorLimits& limits) { limits_ = limits; }
  const SupervisorLimits& limits() const { return limits_; }
  // The cores a job is given: its processes, each with its rollout threads.
  static int workers_of(const workers::JobSpec& spec);
  std::filesystem::path job_dir(const JobRecord& job) const;

  // The table's running jobs, as a previous daemon left them: adopted, told to stop, or (if
  // their process is gone) done or queued at once.
  void adopt_previous();
  // Whether a previous daemon's job process is still being waited for.
  bool adopting() const;
  // Starts the queued jobs that fit (none while `hold`: the daemon stops, or the table is
  // unsaved); fails a queued job that can no longer fit at all.
  void start_queued(bool hold);
  void reap();  // after SIGCHLD
  // Following metrics, checkpoint requests, adopted processes past their deadline.
  void tick();
  // The pidfds of adopted processes (appended); handle() after the poll.
  void add_poll_fds(std::vector<pollfd>& fds) const;
  void handle(std::span<const pollfd> fds);

  bool is_running(const std::string& id) const { return running_.count(id) != 0; }
  int running() const { return static_cast<int>(running_.size()); }
  // Cancels a queued job at once; a running one's process checkpoints and stops, and the
  // job ends cancelled — also when this daemon dies first: the request is in the table
  // (cancel_requested), saved soon (JobRecorder::when_saved tells when).
  void cancel(JobRecord& job);
  void request_checkpoint(const JobRecord& job);
  // For a daemon on its way out: stops every running job (checkpointed, queued to resume
  // at the next start) and waits for them, killing what is past kStopTimeoutS.
  void stop_all();

 private:
  struct RunningJob;
  void start(JobRecord& job);
  void finish(JobRecord& job, int status);
  void finish_adopted(JobRecord& job);
  // Saves the job's new state, logs it and tells its watchers: an end event, or an
  // interruption for a job queued again.
  void record_change(JobRecord& job);
  bool crashed_and_restarts(const JobRecord& job, int status, const std::string& reason, std::string& refusal);
  void follow_metrics(JobRecord& job, RunningJob& running);
  workers::MpirunLauncher mpirun_launcher() const;
  int workers_in_use() const;

  std::filesystem::path state_dir_;
  JobRecorder& recorder_;
  Log& log_;
  Notify notify_;
  SupervisorLimits limits_;
  std::map<std::string, std::unique_ptr<RunningJob>> running_;  // by job id
  // A job process killed by a signal restarts from its checkpoint within its spec's
  // max_respawns per respawn_window, like a worker (by job id, for this daemon's life).
  std::map<std::string, workers::RespawnBudget> restarts_;
  double last_checkpoint_request_ = 0;
  bool segments_pending_ = false;  // dead daemons' segments wait for the adopted processes
};

}  // namespace quadcrl::daemon
