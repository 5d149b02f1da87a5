#include "daemon/quadcrld/server.hpp"

#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <cstring>
#include <memory>
#include <thread>

#include "daemon/common/daemon_runtime.hpp"
#include "daemon/common/service_manager.hpp"
#include "daemon/quadcrld/job_files.hpp"
#include "daemon/quadcrld/submit_checks.hpp"
#include "workers/training/metrics_rows.hpp"

namespace quadcrl::daemon {

namespace {

constexpr int kTickMs = 200;

int hardware_workers() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

SupervisorLimits limits_of(const DaemonConfig& c) {
  return {c.max_jobs,           c.max_workers == 0 ? hardware_workers() : c.max_workers,
          c.checkpoint_seconds, c.mpirun,
          c.mpirun_options,     c.quadcrl_program};
}

std::filesystem::path canonical_plugin_dir(const std::string& dir) {
  if (dir.empty()) return {};
  std::error_code error;
  std::filesystem::path canonical = std::filesystem::canonical(dir, error);
  if (error || !std::filesystem::is_directory(canonical))
    throw std::invalid_argument("--plugin-dir: " + dir + " is not a directory");
  return canonical;
}

// What the vetting thread found: the spec to record, or the error to answer with.
struct Vetted {
  workers::JobSpec spec;
  std::string code, message;  // code empty: vetted
};

// The state directory's lock file; the directory is made if missing.
std::filesystem::path state_lock_file(const std::filesystem::path& state_dir) {
  std::filesystem::create_directories(state_dir);
  return state_dir / "quadcrld.lock";
}

}  // namespace

void DaemonConfig::validate() const {
  if (max_jobs < 1 || max_jobs > 1024) throw std::invalid_argument("max-jobs must be in [1, 1024]");
  if (max_workers < 0 || max_workers > 4096) throw std::invalid_argument("max-workers must be in [0, 4096]");
  if (!(checkpoint_seconds >= 0 && checkpoint_seconds <= 1e6))
    throw std::invalid_argument("checkpoint-seconds must be in [0, 10^6]");
  clients.validate();
  parse_log_level(log_level);
  if (state_dir.empty()) throw std::invalid_argument("no state directory (--state-dir, or STATE_DIRECTORY from systemd)");
}

Server::Server(const DaemonConfig& config, Log& log, int listen_fd, std::function<DaemonConfig()> reload)
    : config_((config.validate(), config)),
      log_(log),
      reload_(std::move(reload)),
      state_dir_(config.state_dir),
      admin_gid_(admin_group_id(config_.admin_group)),
      plugin_dir_(canonical_plugin_dir(config_.plugin_dir)),
      state_lock_(state_lock_file(state_dir_), "the state directory " + state_dir_.string(),
                  "another quadcrld runs on it: stop that one, or give this one another --state-dir"),
      recorder_(state_dir_, log_),
      supervisor_(state_dir_, recorder_, log_,
                  [this](const JobRecord& job, const std::string& line) { notify_watchers(job, line); }) {
  supervisor_.set_limits(limits_of(config_));
  // SIGUSR1 is blocked too (and never read): job processes inherit the mask, so a checkpoint
  // request that reaches one before its handler is installed waits instead of killing it.
  signal_fd_ = create_signal_fd({SIGCHLD, SIGTERM, SIGINT, SIGHUP}, {SIGUSR1});
  recorder_.settle_folders_aside();
  supervisor_.adopt_previous();
  report_unknown_folders();
  const LineServerConfig lines{"quadcrld", config_.socket_path, config_.group, config_.clients, kMaxLineBytes};
  lines_ = std::make_unique<LineServer>(lines, log_, listen_fd,
                                        [this](Client& c, const std::string& line) { return handle(c, line); });
  log_.info("listening on " + (lines_->owns_socket_file() ? config_.socket_path : std::string("the socket passed by systemd")) +
            "; state in " + state_dir_.string() + "; up to " + std::to_string(config_.max_jobs) + " jobs and " +
            std::to_string(supervisor_.limits().max_workers) + " workers");
}

Server::~Server() {
  lines_.reset();
  if (signal_fd_ >= 0) ::close(signal_fd_);
}

// A job folder the table does not know (not the work of a daemon) is reported and left alone.
void Server::report_unknown_folders() {
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator(state_dir_ / "jobs", error)) {
    const std::string name = entry.path().filename();
    if (!name.starts_with('.') && !recorder_.table().find(name))
      log_.warning("job folder " + entry.path().string() + " belongs to no job (no record in " +
                   recorder_.table().records_dir().string() + ")");
  }
}

void Server::reconfigure(const DaemonConfig& c) {
  c.validate();
  config_.max_jobs = c.max_jobs;
  config_.max_workers = c.max_workers;
  config_.checkpoint_seconds = c.checkpoint_seconds;
  config_.clients = c.clients;
  config_.mpirun = c.mpirun;
  config_.mpirun_options = c.mpirun_options;
  config_.quadcrl_program = c.quadcrl_program;
  supervisor_.set_limits(limits_of(config_));
  lines_->set_limits(c.clients);
  log_.info("configuration reloaded: up to " + std::to_string(config_.max_jobs) + " jobs and " +
            std::to_string(supervisor_.limits().max_workers) + " workers");
}

bool Server::run() {
  start_queued_jobs();
  notify_service_manager("READY=1\nSTATUS=serving");
  while (!stopping_) {
    poll_fds_.assign({{signal_fd_, POLLIN, 0}, {recorder_.fd(), POLLIN, 0}, {vetting_.fd(), POLLIN, 0}});
    supervisor_.add_poll_fds(poll_fds_);
    lines_->serve(poll_fds_, kTickMs);
    if (poll_fds_[0].revents) handle_signals();
    if (poll_fds_[1].revents) recorder_.finish();
    if (poll_fds_[2].revents) vetting_.finish();
    supervisor_.handle(std::span(poll_fds_).subspan(3));
    tick();
  }
  notify_service_manager("STOPPING=1\nSTATUS=stopping: checkpointing the running jobs");
  log_.info("stopping: no new requests; checkpointing and stopping " + std::to_string(supervisor_.running()) + " running jobs");
  supervisor_.stop_all();
  vetting_.drain();  // submits checked meanwhile are refused: the daemon stops
  if (!recorder_.save_before_exit()) {
    log_.error("stopped, but the job table could not be saved: the records in " + recorder_.table().jobs_dir().string() +
               " hold an older state (jobs it shows running resume at the next start)");
    return false;
  }
  log_.info("stopped");
  return true;
}

nlohmann::json Server::handle(Client& c, const std::string& line) {
  const Request r = parse_request(line);
  switch (r.command) {
    case Command::kSubmit:
      return submit(c, r.spec);
    case Command::kStatus:
      return r.job.empty() ? list(c) : status(r.job);
    case Command::kList:
      return list(c);
    case Command::kCancel:
      return cancel(c, r.job);
    case Command::kForget:
      return forget(c, r.job);
    case Command::kWatch:
      watch(c, r.job);
      return nullptr;
    case Command::kMetrics:
      return metrics(r.job, r.rows, r.file);
    case Command::kCheckpoint:
      return checkpoint(peer_credentials(c.fd), r.job);
    case Command::kShutdown:
      return shutdown(peer_credentials(c.fd));
  }
  throw ProtocolError("unknown_command", "unknown command");
}

nlohmann::json Server::shutdown(const Credentials& peer) {
  if (!is_admin(peer, admin_gid_))
    throw ProtocolError("forbidden", "only the daemon's user, root or the --admin-group may shut quadcrld down");
  log_.info("shutdown requested by a client (uid " + std::to_string(peer.uid) + ")");
  stopping_ = true;
  return {{"stopping", true}};
}

JobRecord& Server::own_job(const Credentials& peer, const std::string& id, const char* action) {
  JobRecord& j = existing_job(id);
  if (j.owner.uid != peer.uid && !is_admin(peer, admin_gid_))
    throw ProtocolError("forbidden", std::string("job ") + id +
                                         " is another user's; only its owner, the daemon's user, root or the "
                                         "--admin-group may " +
                                         action + " it");
  return j;
}

JobRecord& Server::existing_job(const std::string& id) {
  JobRecord* j = recorder_.table().find(id);
  if (!j || !recorder_.recorded(id)) throw ProtocolError("not_found", "no job " + id);
  return *j;
}

void Server::check_fits(const workers::JobSpec& spec) const {
  const int workers = JobSupervisor::workers_of(spec), most = supervisor_.limits().max_workers;
  if (workers > most)
    throw ProtocolError("bad_field", "spec.workers: " + std::to_string(workers) +
                                         " (worker processes × rollout_threads) exceeds this daemon's " + std::to_string(most) +
                                         " workers");
}

// Answered once the spec's files are checked (on the vetting thread) and the job is recorded
// (on the disk thread); the client's later requests wait for that answer.
nlohmann::json Server::submit(Client& c, const workers::JobSpec& spec) {
  // A submit read with the shutdown that came before it, in one write.
  if (stopping_) throw ProtocolError("invalid_state", "quadcrld is stopping: it takes no new job");
  check_fits(spec);
  const Credentials peer = peer_credentials(c.fd);
  const std::uint64_t ticket = lines_->defer(c);
  auto vetted = std::make_shared<Vetted>();
  vetting_.post(
      [vetted, peer, spec, plugin_dir = plugin_dir_] {
        try {
          vetted->spec = vetted_spec(peer, spec, plugin_dir);
        } catch (const ProtocolError& e) {
          *vetted = {spec, e.code, e.what()};
        } catch (const std::exception& e) {
          *vetted = {spec, "internal", e.what()};
        }
      },
      [this, ticket, peer, vetted] {
        if (!vetted->code.empty()) {
          lines_->answer(ticket, error_line(vetted->code, vetted->message));
          return;
        }
        submit_vetted(ticket, peer, vetted->spec);
      });
  return nullptr;
}

void Server::submit_vetted(std::uint64_t ticket, const Credentials& peer, const workers::JobSpec& spec) {
  try {
    if (stopping_) throw ProtocolError("invalid_state", "quadcrld is stopping: it takes no new job");
    check_fits(spec);  // again: a reload may have lowered the limit meanwhile
  } catch (const ProtocolError& e) {
    lines_->answer(ticket, error_line(e.code, e.what()));
    return;
  }
  recorder_.record_submit(spec, peer, [this, ticket, spec](const std::string& id, const std::optional<ProtocolError>& error) {
    if (error) {
      lines_->answer(ticket, error_line(error->code, error->what()));
      return;
    }
    log_.info("job " + id + " queued: " + spec.env.task + ", " + spec.mode + ", " +
              std::to_string(JobSupervisor::workers_of(spec)) + " workers, " + std::to_string(spec.max_steps) + " steps");
    start_queued_jobs();
    const JobRecord& job = *recorder_.table().find(id);
    lines_->answer(ticket, ok_line({{"job", id}, {"state", to_string(job.state)}, {"dir", supervisor_.job_dir(job).string()}}));
  });
}

nlohmann::json Server::status(const std::string& id) {
  const JobRecord& j = existing_job(id);
  nlohmann::json out = to_json(j);
  out["dir"] = supervisor_.job_dir(j).string();
  out["checkpoint"] = (supervisor_.job_dir(j) / "checkpoint.qcrl").string();
  return {{"job", out}};
}

// Written straight into its line (json_lines.hpp, JsonObjectWriter): a table of thousands
// of jobs is answered within milliseconds.
nlohmann::json Server::list(Client& c) {
  std::string line = "{\"ok\":true,\"jobs\":[";
  bool first = true;
  for (const JobRecord& j : recorder_.table().jobs()) {
    if (!recorder_.recorded(j.id)) continue;
    if (!first) line += ',';
    first = false;
    JsonObjectWriter entry(line);
    for_each_progress_field(j, [&](std::string_view key, const auto& value) { entry.field(key, value); });
    entry.field("task", j.spec.env.task).field("mode", j.spec.mode).field("workers", JobSupervisor::workers_of(j.spec));
    if (!j.error.empty()) entry.field("error", j.error);
  }
  line += "]}\n";
  lines_->send(c, line);
  return nullptr;
}

// Answered once the cancel is on disk: a daemon that dies before the job has stopped leaves
// a table in which it is cancelled, not one from which it resumes.
nlohmann::json Server::cancel(Client& c, const std::string& id) {
  JobRecord& j = own_job(peer_credentials(c.fd), id, "cancel");
  if (is_final(j.state)) throw ProtocolError("invalid_state", "job " + id + " is already " + to_string(j.state));
  supervisor_.cancel(j);
  const std::uint64_t ticket = lines_->defer(c);
  recorder_.when_saved(j, [this, ticket, id](const std::optional<ProtocolError>& error) {
    if (error) {
      lines_->answer(
          ticket, error_line(error->code, std::string(error->what()) + " (the job stops now; a daemon restarted before the table "
                                                                       "is saved resumes it)"));
      return;
    }
    lines_->answer(ticket, ok_line({{"job", id}, {"state", to_string(recorder_.table().find(id)->state)}}));
  });
  return nullptr;
}

// Answered once the job's folder is gone from the job folders (a daemon restarted after the
// answer never shows it again).
nlohmann::json Server::forget(Client& c, const std::string& id) {
  const JobRecord& j = own_job(peer_credentials(c.fd), id, "forget");
  if (!is_final(j.state))
    throw ProtocolError("invalid_state", "job " + id + " is " + to_string(j.state) + ": cancel it first, or let it end");
  const std::uint64_t ticket = lines_->defer(c);
  recorder_.forget(id, [this, ticket, id](const std::optional<ProtocolError>& error) {
    if (error) {
      lines_->answer(ticket, error_line(error->code, error->what()));
      return;
    }
    log_.info("job " + id + " forgotten: its record and folder are removed");
    lines_->answer(ticket, ok_line({{"job", id}, {"forgotten", true}}));
  });
  return nullptr;
}

nlohmann::json Server::metrics(const std::string& id, int rows, const std::string& file) {
  const JobRecord& j = existing_job(id);
  nlohmann::json out = nlohmann::json::array();
  for (const std::string& line : last_lines(supervisor_.job_dir(j) / (file + ".csv"), rows)) out.push_back(csv_numbers(line));
  return {{"job", id},
          {"columns", workers::columns_of(file == "eval" ? workers::kEvalHeader : workers::kMetricsHeader)},
          {"rows", out}};
}

nlohmann::json Server::checkpoint(const Credentials& peer, const std::string& id) {
  const JobRecord& j = own_job(peer, id, "checkpoint");
  if (j.state != JobState::kRunning)
    throw ProtocolError("invalid_state", "job " + id + " is " + to_string(j.state) + ", not running");
  supervisor_.request_checkpoint(j);
  return {{"job", id}, {"requested", true}, {"checkpoint", (supervisor_.job_dir(j) / "checkpoint.qcrl").string()}};
}

void Server::watch(Client& c, const std::string& id) {
  const JobRecord& j = existing_job(id);
  nlohmann::json first = progress_of(j);
  first["event"] = "watching";
  lines_->send(c, ok_line(first));
  if (is_final(j.state)) {
    lines_->send(c, ok_line({{"event", "end"}, {"job", id}, {"state", to_string(j.state)}, {"error", j.error}}));
    return;
  }
  c.following = id;
}

void Server::notify_watchers(const JobRecord& job, const std::string& line) {
  if (!lines_) return;  // adopted jobs found ended before the socket is served
  const bool end = is_final(job.state);
  for (auto& [fd, c] : lines_->clients()) {
    if (c->following != job.id) continue;
    lines_->send(*c, line);
    if (end) c->following.clear();
  }
}

void Server::handle_signals() {
  signalfd_siginfo info{};
  while (::read(signal_fd_, &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
    switch (info.ssi_signo) {
      case SIGCHLD:
        supervisor_.reap();
        break;
      case SIGHUP:
        reload();
        break;
      default:
        log_.info(std::string("received ") + strsignal(static_cast<int>(info.ssi_signo)));
        stopping_ = true;
    }
  }
}

void Server::reload() {
  try {
    reconfigure(reload_());
  } catch (const std::exception& e) {
    log_.error(std::string("SIGHUP: the configuration was not reloaded: ") + e.what());
  }
}

void Server::tick() {
  supervisor_.tick();
  recorder_.retry();
  start_queued_jobs();
}

// No job starts while the table is unsaved: its start could not be recorded.
void Server::start_queued_jobs() { supervisor_.start_queued(stopping_ || recorder_.unsaved()); }

}  // namespace quadcrl::daemon
