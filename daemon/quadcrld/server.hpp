// quadcrld's server: one thread, one poll() loop (daemon/common/line_server.hpp) over the control
// socket, its clients, a signalfd (SIGCHLD, SIGTERM, SIGINT, SIGHUP) and a 200-ms tick. It owns the job table,
// starts queued jobs as job processes (daemon/quadcrld/job_process.hpp) within the configured limits,
// follows their metrics.csv for status and watch, and turns their exits into job states.
// Nothing in the loop blocks: clients are non-blocking with bounded buffers.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "daemon/common/credentials.hpp"
#include "daemon/quadcrld/job_table.hpp"
#include "daemon/common/line_server.hpp"
#include "daemon/common/log.hpp"
#include "workers/jobs/hosts.hpp"
#include "workers/supervision/worker_pool.hpp"
#include "daemon/quadcrld/protocol.hpp"

namespace quadcrl::daemon {

struct DaemonConfig {
  std::string socket_path;  // default: $RUNTIME_DIRECTORY/quadcrld.sock
  std::string state_dir;    // default: $STATE_DIRECTORY
  int max_jobs = 1;          // running at once
  int max_workers = 0;       // worker processes over all running jobs (0: the core count)
  double checkpoint_seconds = 300.0;  // ask running jobs for a checkpoint this often (0: never)
  std::string log_level = "info";
  std::string log_file;      // empty: stderr (the journal under systemd)
  std::string group;         // clients of this group may connect too (besides the daemon's user and root)
  std::string admin_group;   // its members may also stop the daemon and cancel anyone's jobs
  std::string plugin_dir;    // a daemon that is not root runs other users' plugins only from here
  std::string mpirun = "mpirun";  // runs the jobs that name hosts (job_process.hpp)
  std::string mpirun_options;     // before the job's own, split on spaces
  std::string quadcrl_program;    // the rank program; default: the quadcrl beside quadcrld
  ClientLimits clients;

  void validate() const;  // throws std::invalid_argument
};

class Server {
 public:
  // Opens the state directory and the job table, and recovers jobs a previous daemon left
  // running. `listen_fd` >= 0: a socket passed by systemd; otherwise one is created.
  // `reload` re-reads the configuration on SIGHUP (and may throw: the old one stays).
  Server(const DaemonConfig& config, Log& log, int listen_fd, std::function<DaemonConfig()> reload);
  ~Server();

  // Serves until SIGTERM, SIGINT or a shutdown request; then checkpoints and stops the
  // running jobs (they resume when a daemon starts again) and returns whether the job table
  // holds how they ended (false: its last save failed, jobs.json holds an older state).
  bool run();
  // The new limits (socket, state directory, groups and plugin folder stay as they were).
  void reconfigure(const DaemonConfig& config);

 private:
  using Client = LineServer::Client;
  struct RunningJob;

  nlohmann::json handle(Client& c, const std::string& line);
  nlohmann::json submit(const Credentials& peer, const workers::JobSpec& spec);
  nlohmann::json status(const std::string& id);
  nlohmann::json list();
  nlohmann::json cancel(const Credentials& peer, const std::string& id);
  nlohmann::json metrics(const std::string& id, int rows, const std::string& file);
  nlohmann::json checkpoint(const Credentials& peer, const std::string& id);
  nlohmann::json shutdown(const Credentials& peer);
  JobRecord& own_job(const Credentials& peer, const std::string& id, const char* action);
  // The task to record: `task` itself, or — a plugin of another user run by a daemon that
  // is not root — its library's canonical path once vetted in --plugin-dir (else forbidden).
  std::string vetted_task(const Credentials& peer, const std::string& task) const;
  void watch(Client& c, const std::string& id);

  void handle_signals();
  void reload();
  void tick();
  void start_queued_jobs();
  void start_job(JobRecord& job);
  void reap_jobs();
  void finish_job(JobRecord& job, int status);
  // Saves and logs the job's new state and tells its watchers: an end event, or an
  // interruption for a job queued again.
  void record_change(JobRecord& job);
  // Whether a job whose process `signal` killed may restart; if not, `refusal` says why.
  bool crashed_and_restarts(const JobRecord& job, int status, const std::string& reason, std::string& refusal);
  bool restart_after_crash(const JobRecord& job, const std::string& why, std::string& refusal);
  workers::MpirunLauncher mpirun_launcher() const;
  void follow_metrics(JobRecord& job, RunningJob& running);
  void notify_watchers(const JobRecord& job, const std::string& line);
  void recover_jobs();
  void remove_leftovers();
  void shutdown_jobs();
  bool save_table();
  std::string record_submit(const workers::JobSpec& spec, const Credentials& owner);  // the new job's id
  JobRecord& existing_job(const std::string& id);
  std::filesystem::path job_dir(const JobRecord& job) const;

  DaemonConfig config_;
  Log& log_;
  std::function<DaemonConfig()> reload_;
  std::filesystem::path state_dir_;
  JobTable table_;
  gid_t admin_gid_ = kNoGroup;
  std::filesystem::path plugin_dir_;           // canonical; empty: none
  int signal_fd_ = -1;
  std::unique_ptr<LineServer> lines_;  // created after the jobs are recovered
  bool stopping_ = false;
  // The last save of the table failed: no job starts (its start could not be recorded) and
  // every tick tries again.
  bool table_unsaved_ = false;
  std::map<std::string, std::unique_ptr<RunningJob>> running_;  // by job id
  // A job process killed by a signal restarts from its checkpoint within its spec's
  // max_respawns per respawn_window, like a worker (by job id, for this daemon's life).
  std::map<std::string, workers::RespawnBudget> restarts_;
  double last_checkpoint_request_ = 0;
};

}  // namespace quadcrl::daemon
