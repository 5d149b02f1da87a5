#include "daemon/quadcrld/server.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <functional>
#include <sstream>
#include <system_error>
#include <thread>
#include <vector>

#include "core/clock.hpp"
#include "daemon/common/daemon_runtime.hpp"
#include "daemon/quadcrld/job_process.hpp"
#include "daemon/quadcrld/job_segments.hpp"
#include "policy/io/atomic_file.hpp"
#include "policy/io/binary_io.hpp"
#include "policy/checkpoint.hpp"
#include "shm/parameter_store.hpp"
#include "core/process_identity.hpp"
#include "sim/plugins/env_plugin.hpp"
#include "workers/demos/warm_start.hpp"
#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::daemon {

namespace {

constexpr int kTickMs = 200;
constexpr double kStopTimeoutS = 120.0;


// The cores a job is given: its processes, each with its rollout threads.
int job_workers(const workers::JobSpec& s) { return (s.mode == "serial" ? 1 : s.workers) * s.rollout_threads; }


constexpr std::size_t kMaxMetricsBytesPerTick = 1 << 20;

// A file of a job's folder, or an invalid descriptor: the folder is the job owner's, so no
// symbolic link is followed, no FIFO blocks the loop, and only a regular file is read.
OwnedFd open_job_file(const std::filesystem::path& p) {
  OwnedFd file(::open(p.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_NOCTTY | O_CLOEXEC));
  struct stat st {};
  if (file.get() >= 0 && (::fstat(file.get(), &st) != 0 || !S_ISREG(st.st_mode))) return OwnedFd();
  return file;
}

// The last `max_bytes` of a job's file; empty if it cannot be read.
std::string tail_of(const std::filesystem::path& p, std::uintmax_t max_bytes) {
  const OwnedFd file = open_job_file(p);
  if (file.get() < 0) return "";
  const std::uintmax_t size = file_size(file);
  const std::uintmax_t start = size - std::min(size, max_bytes);
  return read_at(file, start, static_cast<std::size_t>(size - start));
}

// The last `rows` lines of a CSV file (at most 4 MiB of it), header excluded.
std::vector<std::string> last_lines(const std::filesystem::path& p, int rows) {
  std::istringstream in(tail_of(p, std::min(4 << 20, (rows + 2) * 256)));
  std::vector<std::string> lines;
  std::string line;
  std::getline(in, line);  // the header, or a partial line
  while (std::getline(in, line))
    if (!line.empty()) lines.push_back(line);
  if (lines.size() > static_cast<std::size_t>(rows)) lines.erase(lines.begin(), lines.end() - rows);
  return lines;
}

std::vector<double> csv_numbers(const std::string& line) {
  std::vector<double> out;
  std::istringstream s(line);
  for (std::string field; std::getline(s, field, ',');) out.push_back(std::strtod(field.c_str(), nullptr));
  return out;
}

// The last line of a job's text file (from its last 4 KiB); empty if there is none.
std::string last_line(const std::filesystem::path& p) {
  std::string tail = tail_of(p, 4096);
  while (!tail.empty() && tail.back() == '\n') tail.pop_back();
  return tail.substr(tail.rfind('\n') + 1);  // npos + 1: all of it
}

// Whether the job process in `dir` ended its last run finished (not stopped, not failed): the
// last line it writes to its log says so (daemon/quadcrld/job_process.cpp).
bool finished_by_its_log(const std::filesystem::path& dir) { return last_line(dir / "log").starts_with("finished after "); }

// Where a submitted job's folder is written before the table records the job.
std::filesystem::path staged_submit(const std::filesystem::path& state_dir) { return state_dir / "jobs" / ".submit"; }

// A change the table could not record, as the client is told: disk_full when the disk is
// (ENOSPC, EDQUOT), io_error otherwise.
ProtocolError unrecorded(const std::filesystem::path& state_dir, const std::system_error& e) {
  const int error = e.code().default_error_condition().value();
  return ProtocolError(error == ENOSPC || error == EDQUOT ? "disk_full" : "io_error",
                       "cannot record the job in " + state_dir.string() + ": " + e.what());
}

nlohmann::json progress_of(const JobRecord& j) {
  return {{"job", j.id},          {"state", to_string(j.state)},   {"env_steps", j.env_steps},
          {"max_steps", j.spec.max_steps}, {"max_seconds", j.spec.max_seconds}, {"updates", j.updates},
          {"wall_s", j.wall_s},   {"mean_return", j.mean_return},  {"steps_per_s", j.steps_per_s}};
}

// Checks what the first bytes of a file the spec names tell — opened as the client, read no
// further: the job process, running as the client, reads the whole file. `check` throws.
void check_file_head(const Credentials& peer, const std::string& field, const std::string& what, const std::string& path,
                     const std::function<void(const std::string&)>& check) {
  try {
    const OwnedFd file = open_as(peer, path);
    try {
      if (file_size(file) > policy::kMaxBinaryFileBytes) throw std::runtime_error("larger than 1 GiB");
      check(read_at(file, 0, policy::kCheckpointHeadBytes));
    } catch (const std::exception& e) {
      throw std::runtime_error(what + " " + path + ": " + e.what());
    }
  } catch (const std::exception& e) {
    throw ProtocolError("bad_field", "spec." + field + ": " + e.what());
  }
}

void check_resume(const Credentials& peer, const workers::JobSpec& spec) {
  check_file_head(peer, "resume", "checkpoint", spec.resume, [&](const std::string& head) {
    const std::string task = policy::checkpoint_task(head);
    if (task != spec.env.task) throw std::runtime_error("it was trained on '" + task + "'");
  });
}

void check_warm_start(const Credentials& peer, const workers::JobSpec& spec) {
  check_file_head(peer, "warm_start", "demonstrations", spec.warm_start,
                  [&](const std::string& head) { workers::check_warm_start_head(head, spec.env.task); });
}

// The hostfile, read as the client: its hosts must be names the job can run on.
void check_hostfile(const Credentials& peer, const std::string& path) {
  try {
    const OwnedFd file = open_as(peer, path);
    if (file_size(file) > workers::kMaxHostfileBytes) throw workers::FieldError("hostfile", path + " is larger than 1 MiB");
    workers::parse_hostfile(read_at(file, 0, static_cast<std::size_t>(file_size(file))), path);
  } catch (const workers::FieldError& e) {
    throw ProtocolError("bad_field", std::string("spec.") + e.what());
  } catch (const std::exception& e) {
    throw ProtocolError("bad_field", "spec.hostfile: " + path + ": " + e.what());
  }
}

}  // namespace

void DaemonConfig::validate() const {
  if (max_jobs < 1 || max_jobs > 1024) throw std::invalid_argument("max-jobs must be in [1, 1024]");
  if (max_workers < 0 || max_workers > 4096) throw std::invalid_argument("max-workers must be in [0, 4096]");
  if (!(checkpoint_seconds >= 0 && checkpoint_seconds <= 1e6)) throw std::invalid_argument("checkpoint-seconds must be in [0, 10^6]");
  clients.validate();
  parse_log_level(log_level);
  if (state_dir.empty()) throw std::invalid_argument("no state directory (--state-dir, or STATE_DIRECTORY from systemd)");
}

struct Server::RunningJob {
  pid_t pid = 0;
  std::string store;  // its shared-memory store (job_segments.hpp)
  int report_fd = -1;  // the read end of the job process's report pipe
  std::uintmax_t metrics_offset = 0;
  bool cancel = false;     // stop it and mark it cancelled
  bool interrupt = false;  // stop it and resume it later (daemon shutdown)
};

Server::Server(const DaemonConfig& config, Log& log, int listen_fd, std::function<DaemonConfig()> reload)
    : config_((config.validate(), config)),
      log_(log),
      reload_(std::move(reload)),
      state_dir_(config.state_dir),
      table_((std::filesystem::create_directories(state_dir_ / "jobs"), state_dir_ / "jobs.json")) {
  if (config_.max_workers == 0) config_.max_workers = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // SIGUSR1 is blocked too (and never read): job processes inherit the mask, so a checkpoint
  // request that reaches one before its handler is installed waits instead of killing it.
  admin_gid_ = admin_group_id(config_.admin_group);
  if (!config_.plugin_dir.empty()) {
    std::error_code error;
    plugin_dir_ = std::filesystem::canonical(config_.plugin_dir, error);
    if (error || !std::filesystem::is_directory(plugin_dir_))
      throw std::invalid_argument("--plugin-dir: " + config_.plugin_dir + " is not a directory");
  }
  signal_fd_ = create_signal_fd({SIGCHLD, SIGTERM, SIGINT, SIGHUP}, {SIGUSR1});
  last_checkpoint_request_ = monotonic_s();
  recover_jobs();
  remove_leftovers();
  const LineServerConfig lines{"quadcrld", config_.socket_path, config_.group, config_.clients, kMaxLineBytes};
  lines_ = std::make_unique<LineServer>(lines, log_, listen_fd, [this](Client& c, const std::string& line) { return handle(c, line); });
  log_.info("listening on " + (lines_->owns_socket_file() ? config_.socket_path : std::string("the socket passed by systemd")) +
            "; state in " + state_dir_.string() + "; up to " + std::to_string(config_.max_jobs) + " jobs and " +
            std::to_string(config_.max_workers) + " workers");
}

Server::~Server() {
  lines_.reset();
  if (signal_fd_ >= 0) ::close(signal_fd_);
}

void Server::reconfigure(const DaemonConfig& c) {
  c.validate();
  config_.max_jobs = c.max_jobs;
  config_.max_workers = c.max_workers == 0 ? static_cast<int>(std::max(1u, std::thread::hardware_concurrency())) : c.max_workers;
  config_.checkpoint_seconds = c.checkpoint_seconds;
  config_.clients = c.clients;
  config_.mpirun = c.mpirun;
  config_.mpirun_options = c.mpirun_options;
  config_.quadcrl_program = c.quadcrl_program;
  lines_->set_limits(c.clients);
  log_.info("configuration reloaded: up to " + std::to_string(config_.max_jobs) + " jobs and " +
            std::to_string(config_.max_workers) + " workers");
}

bool Server::run() {
  start_queued_jobs();
  sd_notify(0, "READY=1\nSTATUS=serving");
  while (!stopping_) {
    pollfd signals{signal_fd_, POLLIN, 0};
    lines_->serve({&signals, 1}, kTickMs);
    if (signals.revents) handle_signals();
    tick();
  }
  sd_notify(0, "STOPPING=1\nSTATUS=stopping: checkpointing the running jobs");
  log_.info("stopping: no new requests; checkpointing and stopping " + std::to_string(running_.size()) + " running jobs");
  shutdown_jobs();
  if (table_unsaved_ && !save_table()) {
    log_.error("stopped, but the job table could not be saved: " + (state_dir_ / "jobs.json").string() +
               " holds an older state (jobs it shows running resume at the next start)");
    return false;
  }
  log_.info("stopped");
  return true;
}

nlohmann::json Server::handle(Client& c, const std::string& line) {
  const Request r = parse_request(line);
  switch (r.command) {
    case Command::kSubmit: return submit(peer_credentials(c.fd), r.spec);
    case Command::kStatus: return r.job.empty() ? list() : status(r.job);
    case Command::kList: return list();
    case Command::kCancel: return cancel(peer_credentials(c.fd), r.job);
    case Command::kWatch: watch(c, r.job); return nullptr;
    case Command::kMetrics: return metrics(r.job, r.rows, r.file);
    case Command::kCheckpoint: return checkpoint(peer_credentials(c.fd), r.job);
    case Command::kShutdown: return shutdown(peer_credentials(c.fd));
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

// A job the peer may act on: its own, or anyone's for an admin.
JobRecord& Server::own_job(const Credentials& peer, const std::string& id, const char* action) {
  JobRecord& j = existing_job(id);
  if (j.owner.uid != peer.uid && !is_admin(peer, admin_gid_))
    throw ProtocolError("forbidden", std::string("job ") + id + " is another user's; only its owner, the daemon's user, root or the "
                                     "--admin-group may " + action + " it");
  return j;
}

// A plugin runs as its submitter when the daemon can act as them (it is root, or they are
// the daemon's user or root). A daemon that is not root would run another user's plugin as
// itself: it takes those only from --plugin-dir, files of its own user or root that no one
// else may change.
std::string Server::vetted_task(const Credentials& peer, const std::string& task) const {
  if (!sim::is_plugin_task(task) || switches_to(peer) || peer.uid == ::geteuid() || peer.uid == 0) return task;
  const std::string refusal = "spec.task: this daemon is not root and runs plugins of other users only from its --plugin-dir" +
                              (plugin_dir_.empty() ? std::string(" (it has none)") : " " + plugin_dir_.string());
  std::error_code error;
  const std::filesystem::path library = std::filesystem::canonical(task.substr(std::string(sim::kPluginTaskPrefix).size()), error);
  struct stat st {};
  const bool vetted = !error && !plugin_dir_.empty() && library.parent_path() == plugin_dir_ && ::stat(library.c_str(), &st) == 0 &&
                      S_ISREG(st.st_mode) && (st.st_uid == 0 || st.st_uid == ::geteuid()) && !(st.st_mode & (S_IWGRP | S_IWOTH));
  if (!vetted) throw ProtocolError("forbidden", refusal);
  // The job loads the file vetted here, not the path given: a link the client can re-point
  // (or a folder of theirs on the way) would otherwise swap the library before the job starts.
  return std::string(sim::kPluginTaskPrefix) + library.string();
}

JobRecord& Server::existing_job(const std::string& id) {
  JobRecord* j = table_.find(id);
  if (!j) throw ProtocolError("not_found", "no job " + id);
  return *j;
}

std::filesystem::path Server::job_dir(const JobRecord& job) const { return state_dir_ / "jobs" / job.id; }

nlohmann::json Server::submit(const Credentials& peer, const workers::JobSpec& submitted) {
  // A submit read with the shutdown that came before it, in one write.
  if (stopping_) throw ProtocolError("invalid_state", "quadcrld is stopping: it takes no new job");
  workers::JobSpec spec = submitted;
  if (job_workers(spec) > config_.max_workers)
    throw ProtocolError("bad_field", "spec.workers: " + std::to_string(job_workers(spec)) +
                                         " (worker processes × rollout_threads) exceeds this daemon's " +
                                         std::to_string(config_.max_workers) + " workers");
  spec.env.task = vetted_task(peer, spec.env.task);
  if (!spec.resume.empty()) check_resume(peer, spec);
  if (!spec.warm_start.empty()) check_warm_start(peer, spec);
  if (!spec.hostfile.empty()) check_hostfile(peer, spec.hostfile);
  const std::string id = record_submit(spec, peer);
  log_.info("job " + id + " queued: " + spec.env.task + ", " + spec.mode + ", " + std::to_string(job_workers(spec)) +
            " workers, " + std::to_string(spec.max_steps) + " steps");
  start_queued_jobs();
  const JobRecord& job = existing_job(id);
  return {{"job", id}, {"state", to_string(job.state)}, {"dir", job_dir(job).string()}};
}

// The job's folder (with its spec.json) is written aside and moved to its name only once the
// table records the job: a job folder never exists without its table entry, and a submit that
// cannot be recorded leaves nothing behind (no folder, no id used).
std::string Server::record_submit(const workers::JobSpec& spec, const Credentials& owner) {
  const std::filesystem::path staged = staged_submit(state_dir_);
  std::string id;
  try {
    std::filesystem::remove_all(staged);
    std::filesystem::create_directory(staged);
    policy::write_file_atomically(staged / "spec.json", to_json(spec).dump(1) + "\n");
    id = table_.add(spec, owner, wall_clock_s()).id;
  } catch (const std::system_error& e) {
    std::error_code ignored;
    std::filesystem::remove_all(staged, ignored);
    throw unrecorded(state_dir_, e);
  }
  std::error_code error;
  std::filesystem::rename(staged, job_dir(existing_job(id)), error);
  if (error) log_.warning("job " + id + ": its folder stays unnamed (" + error.message() + "); the job creates it when it starts");
  return id;
}

nlohmann::json Server::status(const std::string& id) {
  const JobRecord& j = existing_job(id);
  nlohmann::json out = to_json(j);
  out["dir"] = job_dir(j).string();
  out["checkpoint"] = (job_dir(j) / "checkpoint.qcrl").string();
  return {{"job", out}};
}

nlohmann::json Server::list() {
  nlohmann::json jobs = nlohmann::json::array();
  for (const JobRecord& j : table_.jobs()) {
    nlohmann::json p = progress_of(j);
    p["task"] = j.spec.env.task;
    p["mode"] = j.spec.mode;
    p["workers"] = job_workers(j.spec);
    if (!j.error.empty()) p["error"] = j.error;
    jobs.push_back(p);
  }
  return {{"jobs", jobs}};
}

nlohmann::json Server::cancel(const Credentials& peer, const std::string& id) {
  JobRecord& j = own_job(peer, id, "cancel");
  if (is_final(j.state)) throw ProtocolError("invalid_state", "job " + id + " is already " + to_string(j.state));
  if (j.state == JobState::kQueued) {
    j.state = JobState::kCancelled;
    j.finished_unix = wall_clock_s();
    save_table();
    notify_watchers(j, ok_line({{"event", "end"}, {"job", j.id}, {"state", to_string(j.state)}}));
    log_.info("job " + id + " cancelled before it started");
  } else {
    RunningJob& r = *running_.at(id);
    r.cancel = true;
    ::kill(r.pid, SIGTERM);
    log_.info("job " + id + " cancelled; its process checkpoints and stops");
  }
  return {{"job", id}, {"state", to_string(j.state)}};
}

nlohmann::json Server::metrics(const std::string& id, int rows, const std::string& file) {
  const JobRecord& j = existing_job(id);
  const bool evaluations = file == "eval";
  nlohmann::json out = nlohmann::json::array();
  for (const std::string& line : last_lines(job_dir(j) / (file + ".csv"), rows)) out.push_back(csv_numbers(line));
  nlohmann::json columns = nlohmann::json::array();
  std::istringstream header(evaluations ? workers::kEvalHeader : workers::kMetricsHeader);
  for (std::string name; std::getline(header, name, ',');) columns.push_back(name);
  return {{"job", id}, {"columns", columns}, {"rows", out}};
}

nlohmann::json Server::checkpoint(const Credentials& peer, const std::string& id) {
  const JobRecord& j = own_job(peer, id, "checkpoint");
  if (j.state != JobState::kRunning) throw ProtocolError("invalid_state", "job " + id + " is " + to_string(j.state) + ", not running");
  ::kill(running_.at(id)->pid, SIGUSR1);
  return {{"job", id}, {"requested", true}, {"checkpoint", (job_dir(j) / "checkpoint.qcrl").string()}};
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
      case SIGCHLD: reap_jobs(); break;
      case SIGHUP: reload(); break;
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
  reap_jobs();  // a SIGCHLD may be merged with another
  if (table_unsaved_) save_table();
  for (auto& [id, running] : running_)
    if (JobRecord* j = table_.find(id)) follow_metrics(*j, *running);
  const double now = monotonic_s();
  if (config_.checkpoint_seconds > 0 && now - last_checkpoint_request_ >= config_.checkpoint_seconds) {
    for (auto& [id, running] : running_) ::kill(running->pid, SIGUSR1);
    last_checkpoint_request_ = now;
  }
  start_queued_jobs();
}

void Server::follow_metrics(JobRecord& job, RunningJob& running) {
  const OwnedFd file = open_job_file(job_dir(job) / "metrics.csv");
  if (file.get() < 0) return;
  const std::string text = read_at(file, running.metrics_offset, kMaxMetricsBytesPerTick);  // the rest at the next tick
  for (std::size_t start = 0, end; (end = text.find('\n', start)) != std::string::npos; start = end + 1) {  // complete lines only
    running.metrics_offset += end + 1 - start;
    const std::string line = text.substr(start, end - start);
    if (line.rfind("wall_s", 0) == 0) continue;  // the header
    const std::vector<double> v = csv_numbers(line);
    if (v.size() < 9) continue;
    job.wall_s = v[0];
    job.env_steps = static_cast<std::int64_t>(v[1]);
    job.updates = static_cast<std::int64_t>(v[2]);
    job.mean_return = v[3];
    job.steps_per_s = v[8];
    nlohmann::json event = progress_of(job);
    event["event"] = "progress";
    event["kl"] = v[5];  // the update's own figures, which status does not keep
    event["entropy"] = v[6];
    event["value_loss"] = v[7];
    notify_watchers(job, ok_line(event));
  }
}

void Server::start_queued_jobs() {
  if (stopping_ || table_unsaved_) return;
  int workers = 0;
  for (const auto& [id, r] : running_) workers += job_workers(table_.find(id)->spec);
  for (JobRecord& j : table_.jobs()) {
    if (j.state != JobState::kQueued) continue;
    if (job_workers(j.spec) > config_.max_workers) {
      // Queued under a larger --max-workers (a reload, a restart): it would never start,
      // and the queue waits for its head.
      j.state = JobState::kFailed;
      j.error = "needs " + std::to_string(job_workers(j.spec)) + " workers (worker processes × rollout_threads), more than "
                "this daemon's " + std::to_string(config_.max_workers) + " since it was queued";
      record_change(j);
      continue;
    }
    if (static_cast<int>(running_.size()) >= config_.max_jobs || workers + job_workers(j.spec) > config_.max_workers) return;
    start_job(j);
    workers += job_workers(j.spec);
  }
}

void Server::start_job(JobRecord& job) {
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
  auto running = std::make_unique<RunningJob>();
  running->pid = pid;
  running->store = run_id;
  running->report_fd = report[0];
  running_[job.id] = std::move(running);
  job.state = JobState::kRunning;
  job.runner_pid = pid;
  job.runner_start_ticks = process_start_ticks(pid);
  job.started_unix = wall_clock_s();
  ++job.starts;
  job.error.clear();
  save_table();
  log_.info("job " + job.id + " started (process " + std::to_string(pid) + (job.starts > 1 ? ", resuming" : "") + ")");
  sd_notify(0, ("STATUS=" + std::to_string(running_.size()) + " jobs running").c_str());
}

workers::MpirunLauncher Server::mpirun_launcher() const {
  workers::MpirunLauncher launcher;
  launcher.mpirun = config_.mpirun;
  launcher.options = workers::split_options(config_.mpirun_options);
  launcher.program = !config_.quadcrl_program.empty() ? std::filesystem::path(config_.quadcrl_program)
                                                      : std::filesystem::read_symlink("/proc/self/exe").parent_path() / "quadcrl";
  return launcher;
}

void Server::reap_jobs() {
  int status = 0;
  for (pid_t pid; (pid = ::waitpid(-1, &status, WNOHANG)) > 0;)
    for (auto& [id, running] : running_)
      if (running->pid == pid) {
        finish_job(*table_.find(id), status);
        break;
      }
}

void Server::finish_job(JobRecord& job, int status) {
  const std::unique_ptr<RunningJob> running = std::move(running_.at(job.id));
  running_.erase(job.id);
  follow_metrics(job, *running);
  char reason[4096];
  const ssize_t reason_size = ::read(running->report_fd, reason, sizeof reason);
  ::close(running->report_fd);
  const std::string reason_text = reason_size > 0 ? std::string(reason, static_cast<std::size_t>(reason_size)) : "";
  // A job process that ends removes its segment; one killed leaves it (its workers die with it).
  if (shm::ParameterStore::remove(running->store))
    log_.warning("job " + job.id + ": removed /dev/shm/" + shm::ParameterStore::segment_name(running->store) + ", left by its process");
  const bool exited = WIFEXITED(status);
  const int code = exited ? WEXITSTATUS(status) : -1;
  std::string refused_restart;
  if (exited && code == kRunnerFinished) {
    job.state = JobState::kDone;
  } else if (running->cancel) {
    job.state = JobState::kCancelled;
  } else if (running->interrupt || (exited && code == kRunnerStopped) || crashed_and_restarts(job, status, reason_text, refused_restart)) {
    job.state = JobState::kQueued;  // resumes from its checkpoint
  } else {
    job.state = JobState::kFailed;
    job.error = !refused_restart.empty() ? refused_restart
                : !reason_text.empty()   ? reason_text
                : exited                 ? "the job process exited with code " + std::to_string(code) + " (see its log)"
                                         : "the job process was killed by signal " + std::to_string(WTERMSIG(status));
  }
  job.runner_pid = 0;
  job.runner_start_ticks = 0;
  record_change(job);
}

void Server::record_change(JobRecord& job) {
  if (is_final(job.state)) {
    job.finished_unix = wall_clock_s();
    restarts_.erase(job.id);
  }
  save_table();
  (job.state == JobState::kFailed ? log_.error("job " + job.id + " failed: " + job.error)
                                  : log_.info("job " + job.id + " " + to_string(job.state)));
  notify_watchers(job, ok_line({{"event", is_final(job.state) ? "end" : "interrupted"},
                                {"job", job.id},
                                {"state", to_string(job.state)},
                                {"error", job.error},
                                {"env_steps", job.env_steps},
                                {"updates", job.updates},
                                {"mean_return", job.mean_return}}));
}

// A job process killed, or one whose rank on another host was (kRunnerRankDied): a crash,
// restarted from the checkpoint within the job's respawn budget.
bool Server::crashed_and_restarts(const JobRecord& job, int status, const std::string& reason, std::string& refusal) {
  if (WIFSIGNALED(status)) return restart_after_crash(job, "the job process was killed by signal " + std::to_string(WTERMSIG(status)), refusal);
  if (WIFEXITED(status) && WEXITSTATUS(status) == kRunnerRankDied) return restart_after_crash(job, reason, refusal);
  return false;
}

bool Server::restart_after_crash(const JobRecord& job, const std::string& why, std::string& refusal) {
  auto [budget, _] = restarts_.try_emplace(job.id, job.spec.max_respawns, job.spec.respawn_window);
  const bool allowed = budget->second.take(monotonic_ns());
  if (allowed)
    log_.error("job " + job.id + ": " + why + "; restarting it from its checkpoint " + budget->second.taken_text());
  else
    refusal = why + "; giving up: " + budget->second.exhausted_text("restarts") + "; its last checkpoint is kept";
  return allowed;
}

void Server::recover_jobs() {
  bool changed = false;
  for (JobRecord& j : table_.jobs()) {
    if (j.state != JobState::kRunning) continue;
    if (process_alive(j.runner_pid, j.runner_start_ticks)) {
      // The previous daemon's job process, still finishing (it got SIGTERM when that daemon died).
      log_.info("job " + j.id + ": waiting for the previous daemon's process " + std::to_string(j.runner_pid) + " to stop");
      ::kill(j.runner_pid, SIGTERM);
      const double deadline = monotonic_s() + kStopTimeoutS;
      while (process_alive(j.runner_pid, j.runner_start_ticks) && monotonic_s() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (process_alive(j.runner_pid, j.runner_start_ticks)) ::kill(j.runner_pid, SIGKILL);
    }
    j.runner_pid = 0;
    j.runner_start_ticks = 0;
    changed = true;
    if (finished_by_its_log(job_dir(j))) {  // the save that would have said so failed, or never came
      j.state = JobState::kDone;
      j.finished_unix = wall_clock_s();
      log_.info("job " + j.id + " finished before the previous daemon could record it; it is done");
    } else {
      j.state = JobState::kQueued;
      log_.info("job " + j.id + " was running when the previous daemon stopped; it resumes from its last checkpoint");
    }
  }
  if (changed) save_table();
}

// What a daemon that died left: the folder of a submit it had not recorded, and the segments of
// its killed job processes (or any dead daemon's). A job folder the table does not know (not
// the work of a daemon) is reported and left alone.
void Server::remove_leftovers() {
  const std::filesystem::path staged = staged_submit(state_dir_);
  std::error_code error;
  if (std::filesystem::remove_all(staged, error) > 0)
    log_.warning("removed " + staged.string() + ": the folder of a submit the previous daemon did not record");
  for (const std::string& segment : remove_segments_of_dead_daemons())
    log_.warning("removed /dev/shm/" + segment + ": left by a job process of a daemon that is gone");
  for (const auto& entry : std::filesystem::directory_iterator(state_dir_ / "jobs", error))
    if (!table_.find(entry.path().filename()))
      log_.warning("job folder " + entry.path().string() + " belongs to no job in " + (state_dir_ / "jobs.json").string());
}

void Server::shutdown_jobs() {
  for (auto& [id, r] : running_) {
    r->interrupt = true;
    ::kill(r->pid, SIGTERM);
  }
  const double deadline = monotonic_s() + kStopTimeoutS;
  while (!running_.empty()) {
    reap_jobs();
    if (running_.empty()) break;
    if (monotonic_s() > deadline) {
      for (auto& [id, r] : running_) ::kill(r->pid, SIGKILL);
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

bool Server::save_table() {
  try {
    table_.save();
  } catch (const std::exception& e) {
    // Kept in memory; every tick tries again. The previous file stays intact.
    if (!table_unsaved_) log_.error(std::string("could not save the job table (no job starts until it is saved): ") + e.what());
    table_unsaved_ = true;
    return false;
  }
  if (table_unsaved_) log_.info("the job table is saved again");
  table_unsaved_ = false;
  return true;
}

}  // namespace quadcrl::daemon
