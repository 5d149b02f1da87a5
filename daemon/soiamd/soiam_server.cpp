#include "daemon/soiamd/soiam_server.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <system_error>
#include <thread>

#include "core/clock.hpp"
#include "daemon/common/credentials.hpp"
#include "daemon/common/daemon_runtime.hpp"
#include "policy/io/binary_io.hpp"
#include "policy/io/atomic_file.hpp"
#include "policy/soiam/memory_file.hpp"

namespace quadcrl::daemon {

namespace {

using nlohmann::json;
using policy::soiam::DataPool;
using policy::soiam::Recalled;
using policy::soiam::Window;

constexpr int kTickMs = 200;


// The memory file's pool; throws std::runtime_error naming the file if it is damaged or of
// another shape.
std::unique_ptr<DataPool> load_pool(const policy::soiam::PoolConfig& config, const std::filesystem::path& path) {
  try {
    return std::make_unique<DataPool>(config, policy::soiam::load_memory_file(path));
  } catch (const std::invalid_argument& e) {  // a sound file of another shape
    throw std::runtime_error(path.string() + ": " + e.what());
  }
}

// What a client's `load` follows until its loader thread is done (never idle meanwhile).
constexpr const char* kLoading = "load";

bool is_fine(const std::string& network) { return network.ends_with("_fine"); }

// What the coarse networks (those a demonstration always teaches) have seen.
std::int64_t coarse_inputs(const DataPool& pool) {
  std::int64_t n = 0;
  for (const auto& [name, memory] : pool.memories())
    if (!is_fine(name)) n += memory.network().inputs_seen();
  return n;
}

std::int64_t nodes(const DataPool& pool) {
  std::int64_t n = 0;
  for (const auto& [name, memory] : pool.memories()) n += memory.network().size();
  return n;
}

json recalled_json(const Recalled& r) {
  return {{"command", {r.roll, r.pitch, r.vertical}}, {"fine_xy", r.fine_xy}, {"fine_z", r.fine_z}};
}

}  // namespace

// A load in flight: its thread checks the file's first bytes, then reads and parses it
// whole — never the event loop — into `pool`, or says in `error` why not.
struct SoiamServer::Load {
  std::filesystem::path path;
  std::thread thread;
  std::unique_ptr<DataPool> pool;
  std::string error;

  void read(const policy::soiam::PoolConfig& config, const OwnedFd& file) {
    try {
      const std::uintmax_t size = file_size(file);
      if (size > policy::kMaxBinaryFileBytes) throw std::runtime_error("larger than 1 GiB");
      policy::soiam::check_memory_file_head(read_at(file, 0, policy::kFrameHeaderBytes));  // a foreign file is read no further
      pool = std::make_unique<DataPool>(config, policy::soiam::parse_memories(read_at(file, 0, static_cast<std::size_t>(size))));
    } catch (const std::exception& e) {  // damaged, or a sound file of another shape
      error = "memory file " + path.string() + ": " + e.what();
    }
  }
};

void SoiamConfig::validate() const {
  if (memory_path.empty()) throw std::invalid_argument("no memory file (--memory, or STATE_DIRECTORY from systemd)");
  if (!(save_every_s >= 0 && save_every_s <= 1e6)) throw std::invalid_argument("save-every must be in [0, 10^6] s");
  parse_soiam_mode(mode);
  pool_options(pool);
  soinn.validate();
  clients.validate();
  parse_log_level(log_level);
}

SoiamServer::SoiamServer(const SoiamConfig& config, Log& log, int listen_fd)
    : config_((config.validate(), config)), log_(log), mode_(parse_soiam_mode(config.mode)) {
  pool_config_.soinn = config_.soinn;
  pool_config_.options = pool_options(config_.pool);
  if (const int torn = policy::remove_abandoned_temporaries(config_.memory_path))
    log_.warning("removed " + std::to_string(torn) + " temporary file(s) beside " + config_.memory_path + ": saves killed half-way");
  const bool exists = std::filesystem::exists(config_.memory_path);
  pool_ = exists ? load_pool(pool_config_, config_.memory_path) : std::make_unique<DataPool>(pool_config_);
  admin_gid_ = admin_group_id(config_.admin_group);
  signal_fd_ = create_signal_fd({SIGTERM, SIGINT});
  if (::pipe2(load_done_, O_CLOEXEC | O_NONBLOCK) != 0) throw std::system_error(errno, std::generic_category(), "pipe");
  last_save_attempt_ = monotonic_s();
  const LineServerConfig lines{"soiamd", config_.socket_path, config_.group, config_.clients, kMaxSoiamLineBytes};
  lines_ = std::make_unique<LineServer>(lines, log_, listen_fd, [this](Client& c, const std::string& line) { return handle(c, line); });
  log_.info("listening on " + (lines_->owns_socket_file() ? config_.socket_path : std::string("the socket passed by systemd")) +
            "; memory " + config_.memory_path + (exists ? " (loaded, " : " (new, ") +
            std::to_string(nodes(*pool_)) + " nodes); mode " + to_string(mode_));
}

SoiamServer::~SoiamServer() {
  if (load_) load_->thread.join();  // stopped while loading: the load is dropped
  lines_.reset();
  for (int fd : {signal_fd_, load_done_[0], load_done_[1]})
    if (fd >= 0) ::close(fd);
}

bool SoiamServer::run() {
  sd_notify(0, "READY=1\nSTATUS=serving");
  while (!stopping_) {
    pollfd extra[] = {{signal_fd_, POLLIN, 0}, {load_done_[0], POLLIN, 0}};
    lines_->serve(extra, kTickMs);
    if (extra[0].revents) handle_signals();
    if (extra[1].revents) finish_load();
    save_if_due();
  }
  sd_notify(0, "STOPPING=1\nSTATUS=stopping: saving the memory");
  if (!unsaved_) return true;
  try {
    save_memory();
    log_.info("stopped; memory saved to " + config_.memory_path);
    return true;
  } catch (const std::exception& e) {
    log_.error(std::string("stopped, but the memory was not saved (the file holds the previous save): ") + e.what());
    return false;
  }
}

void SoiamServer::handle_signals() {
  signalfd_siginfo info{};
  while (::read(signal_fd_, &info, sizeof info) == static_cast<ssize_t>(sizeof info)) {
    log_.info(std::string("received ") + strsignal(static_cast<int>(info.ssi_signo)));
    stopping_ = true;
  }
}

json SoiamServer::handle(Client& c, const std::string& line) {
  parse_soiam_request(line, request_);
  switch (request_.command) {
    case SoiamCommand::kLearn: return learn();
    case SoiamCommand::kRecall: return recall();
    case SoiamCommand::kStats: return stats();
    case SoiamCommand::kSave: return save();
    case SoiamCommand::kLoad: return load(c);
    case SoiamCommand::kReset:
      pool_ = std::make_unique<DataPool>(pool_config_);
      unsaved_ = true;
      log_.info("memory reset by a client (uid " + std::to_string(c.uid) + ")");
      return {{"reset", true}};
    case SoiamCommand::kMode: return set_mode();
    case SoiamCommand::kShutdown:
      if (!is_admin(peer_credentials(c.fd), admin_gid_))
        throw ProtocolError("forbidden", "only the daemon's user, root or the --admin-group may shut soiamd down");
      log_.info("shutdown requested by a client (uid " + std::to_string(c.uid) + ")");
      stopping_ = true;
      return {{"stopping", true}};
  }
  throw ProtocolError("unknown_command", "unknown command");
}

json SoiamServer::learn() {
  if (mode_ == SoiamMode::kRecall) throw ProtocolError("wrong_mode", "soiamd is in recall mode; it learns nothing");
  if (request_.teacher_delay_steps >= 0 && request_.teacher_delay_steps != pool_->options().teacher_delay_steps) {
    pool_->set_teacher_delay(request_.teacher_delay_steps);
    unsaved_ = true;
  }
  const policy::soiam::DemonstrationLearned l = pool_->learn_demonstration(request_.samples, request_.planes);
  unsaved_ = unsaved_ || l.windows > 0;
  return {{"windows", l.windows}, {"fine", l.fine}, {"inputs", coarse_inputs(*pool_)}};
}

json SoiamServer::recall() {
  if (mode_ == SoiamMode::kLearn) throw ProtocolError("wrong_mode", "soiamd is in learn mode; it recalls nothing");
  Recalled r;
  if (!request_.batch) {
    if (!pool_->recall(request_.windows[0], r)) throw ProtocolError("empty_memory", "nothing has been learned yet");
    return recalled_json(r);
  }
  json commands = json::array();
  for (const Window& w : request_.windows) {
    if (!pool_->recall(w, r)) throw ProtocolError("empty_memory", "nothing has been learned yet");
    commands.push_back(recalled_json(r));
  }
  return {{"commands", std::move(commands)}};
}

json SoiamServer::stats() const {
  json networks = json::object();
  for (const auto& [name, memory] : pool_->memories()) {
    const policy::soiam::Soinn& net = memory.network();
    networks[name] = {{"nodes", net.size()}, {"edges", net.edge_count()}, {"clusters", net.cluster_count()},
                      {"inputs", net.inputs_seen()}};
  }
  const policy::soiam::PoolOptions& o = pool_->options();
  const json pool = {{"undo_teacher_delay", o.undo_teacher_delay}, {"teacher_delay_steps", o.teacher_delay_steps},
                     {"recall", recall_method_name(o.recall)}, {"neighbours", o.neighbours}, {"command_key", command_key_name(o.command_key)}};
  return {{"mode", to_string(mode_)},
          {"pool", pool},
          {"networks", std::move(networks)},
          {"memory_file", config_.memory_path},
          {"unsaved_changes", unsaved_},
          {"last_save_unix", last_save_unix_ > 0 ? json(last_save_unix_) : json(nullptr)}};
}

void SoiamServer::save_memory() {
  const std::filesystem::path path = config_.memory_path;
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  policy::soiam::save_memory_file(path, pool_->memories(), pool_->options());
  unsaved_ = false;
  last_save_unix_ = wall_clock_s();
}

json SoiamServer::save() {
  try {
    save_memory();
  } catch (const std::exception& e) {
    log_.error(std::string("the memory was not saved (the file holds the previous save): ") + e.what());
    throw ProtocolError("io_error", std::string("not saved; the file holds the previous save: ") + e.what());
  }
  return {{"saved", config_.memory_path}, {"bytes", std::filesystem::file_size(config_.memory_path)}};
}

void SoiamServer::save_if_due() {
  const double now = monotonic_s();
  if (!unsaved_ || config_.save_every_s <= 0 || now - last_save_attempt_ < config_.save_every_s) return;
  last_save_attempt_ = now;
  try {
    save_memory();
    log_.debug("memory saved to " + config_.memory_path);
  } catch (const std::exception& e) {
    log_.error(std::string("the memory was not saved (the file holds the previous save; trying again in ") +
               std::to_string(config_.save_every_s) + " s): " + e.what());
  }
}

// The memory file is opened as the daemon, a file the client names as the client; the
// reply follows when the loader thread is done (finish_load).
json SoiamServer::load(Client& c) {
  if (load_) throw ProtocolError("busy", "another load is in progress; try again when it is answered");
  const bool own = request_.path.empty();
  auto load = std::make_unique<Load>();
  load->path = own ? config_.memory_path : request_.path;
  OwnedFd file;
  try {
    file = open_as(own ? own_credentials() : peer_credentials(c.fd), load->path);
  } catch (const UnreadableFile& e) {
    throw ProtocolError("bad_memory_file", std::string(e.what()) + "; the memory is unchanged");
  }
  load->thread = std::thread([this, file = std::move(file), &loading = *load] {
    loading.read(pool_config_, file);
    [[maybe_unused]] const ssize_t n = ::write(load_done_[1], "x", 1);
  });
  load_ = std::move(load);
  c.following = kLoading;
  return nullptr;
}

void SoiamServer::finish_load() {
  char byte;
  while (::read(load_done_[0], &byte, 1) > 0) {
  }
  load_->thread.join();
  const std::unique_ptr<Load> done = std::move(load_);
  std::string reply;
  if (done->pool) {
    pool_ = std::move(done->pool);
    unsaved_ = done->path != config_.memory_path;
    log_.info("memory loaded from " + done->path.string());
    reply = ok_line({{"loaded", done->path.string()}});
  } else {
    reply = error_line("bad_memory_file", done->error + "; the memory is unchanged");
  }
  for (auto& [fd, client] : lines_->clients())
    if (client->following == kLoading) {
      lines_->send(*client, reply);
      client->following.clear();
    }
}

json SoiamServer::set_mode() {
  if (request_.has_mode && request_.mode != mode_) {
    mode_ = request_.mode;
    log_.info(std::string("mode ") + to_string(mode_));
  }
  return {{"mode", to_string(mode_)}};
}

}  // namespace quadcrl::daemon
