// quadcrld's server: one poll() loop (daemon/common/line_server.hpp) over the control socket,
// its clients, a signalfd (SIGCHLD, SIGTERM, SIGINT, SIGHUP), the completions of its two work
// threads and a 200-ms tick. It parses and authorises requests and answers them; what they do
// is its parts':
//   JobRecorder    the job table, saved on its disk thread (daemon/quadcrld/job_recorder.hpp);
//   vetting        a thread that checks the files a submit names (submit_checks.hpp);
//   JobSupervisor  the running jobs: start, reap, restart, follow metrics, adopt the job
//                  processes a previous daemon left (daemon/quadcrld/job_supervisor.hpp).
// Nothing in the loop blocks: clients are non-blocking with bounded buffers, a file read or
// saved is the threads' work (a submit is answered once it is done, its client's later lines
// waiting), and no process is waited for.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/exclusive_lock.hpp"
#include "daemon/common/credentials.hpp"
#include "daemon/common/line_server.hpp"
#include "daemon/common/log.hpp"
#include "daemon/common/work_queue.hpp"
#include "daemon/quadcrld/job_recorder.hpp"
#include "daemon/quadcrld/job_supervisor.hpp"
#include "daemon/quadcrld/protocol.hpp"

namespace quadcrl::daemon {

struct DaemonConfig {
  std::string socket_path;            // default: $RUNTIME_DIRECTORY/quadcrld.sock
  std::string state_dir;              // default: $STATE_DIRECTORY
  int max_jobs = 1;                   // running at once
  int max_workers = 0;                // worker processes over all running jobs (0: the core count)
  double checkpoint_seconds = 300.0;  // ask running jobs for a checkpoint this often (0: never)
  std::string log_level = "info";
  std::string log_file;           // empty: stderr (the journal under systemd)
  std::string group;              // clients of this group may connect too (besides the daemon's user and root)
  std::string admin_group;        // its members may also stop the daemon and cancel anyone's jobs
  std::string plugin_dir;         // a daemon that is not root runs other users' plugins only from here
  std::string mpirun = "mpirun";  // runs the jobs that name hosts (job_process.hpp)
  std::string mpirun_options;     // before the job's own, split on spaces
  std::string quadcrl_program;    // the rank program; default: the quadcrl beside quadcrld
  ClientLimits clients;

  void validate() const;  // throws std::invalid_argument
};

class Server {
 public:
  // Opens the state directory and the job table, and adopts the job processes a previous
  // daemon left running. `listen_fd` >= 0: a socket passed by systemd; otherwise one is
  // created. `reload` re-reads the configuration on SIGHUP (and may throw: the old one stays).
  Server(const DaemonConfig& config, Log& log, int listen_fd, std::function<DaemonConfig()> reload);
  ~Server();

  // Serves until SIGTERM, SIGINT or a shutdown request; then checkpoints and stops the
  // running jobs (they resume when a daemon starts again) and returns whether the job table
  // holds how they ended (false: its last save failed, the job records hold an older state).
  bool run();
  // The new limits (socket, state directory, groups and plugin folder stay as they were).
  void reconfigure(const DaemonConfig& config);

 private:
  using Client = LineServer::Client;

  nlohmann::json handle(Client& c, const std::string& line);
  nlohmann::json submit(Client& c, const workers::JobSpec& spec);
  void submit_vetted(std::uint64_t ticket, const Credentials& peer, const workers::JobSpec& spec);
  nlohmann::json status(const std::string& id);
  nlohmann::json list(Client& c);  // answers itself
  nlohmann::json cancel(Client& c, const std::string& id);
  nlohmann::json forget(Client& c, const std::string& id);
  nlohmann::json metrics(const std::string& id, int rows, const std::string& file);
  nlohmann::json checkpoint(const Credentials& peer, const std::string& id);
  nlohmann::json shutdown(const Credentials& peer);
  void watch(Client& c, const std::string& id);
  // A recorded job the peer may act on: its own, or anyone's for an admin.
  JobRecord& own_job(const Credentials& peer, const std::string& id, const char* action);
  JobRecord& existing_job(const std::string& id);  // recorded; else not_found
  void notify_watchers(const JobRecord& job, const std::string& line);
  // Refuses a job larger than this daemon (bad_field).
  void check_fits(const workers::JobSpec& spec) const;

  void handle_signals();
  void reload();
  void tick();
  void start_queued_jobs();
  void report_unknown_folders();

  DaemonConfig config_;
  Log& log_;
  std::function<DaemonConfig()> reload_;
  std::filesystem::path state_dir_;
  gid_t admin_gid_ = kNoGroup;
  std::filesystem::path plugin_dir_;  // canonical; empty: none
  ExclusiveLock state_lock_;          // before anything in the state directory is read or changed
  JobRecorder recorder_;
  JobSupervisor supervisor_;
  int signal_fd_ = -1;
  std::unique_ptr<LineServer> lines_;
  std::vector<pollfd> poll_fds_;  // reused by run()
  bool stopping_ = false;
  WorkQueue vetting_{"quadcrld-vet"};  // last: its thread stops before what its work reaches
};

}  // namespace quadcrl::daemon
