#include "daemon/soiamd/soiam_server.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include "core/clock.hpp"
#include "daemon/common/credentials.hpp"
#include "daemon/common/daemon_runtime.hpp"
#include "daemon/common/service_manager.hpp"
#include "policy/io/atomic_file.hpp"
#include "policy/io/binary_io.hpp"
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

// A load: the file opened as `who`, its first bytes checked, its CRC in pieces, and only then
// read and parsed whole, on the loader thread — never the event loop; `pool`, or in `error`
// why not.
struct Loaded {
  std::unique_ptr<DataPool> pool;
  std::string error;
};

void load_file(const Credentials& who, const std::filesystem::path& path, const policy::soiam::PoolConfig& config, Loaded& out) {
  try {
    const OwnedFd file = open_as(who, path);
    const std::uintmax_t size = file_size(file);
    if (size > policy::kMaxBinaryFileBytes) throw std::runtime_error("larger than 1 GiB");
    policy::soiam::check_memory_file_head(read_at(file, 0, policy::kFrameHeaderBytes));  // a foreign file is read no further
    policy::check_crc_in_pieces(size, [&](std::uintmax_t at, std::span<char> into) { return read_into(file, at, into); });
    out.pool =
        std::make_unique<DataPool>(config, policy::soiam::parse_memories(read_at(file, 0, static_cast<std::size_t>(size))));
  } catch (const UnreadableFile& e) {
    out.error = e.what();
  } catch (const std::exception& e) {  // damaged, or a sound file of another shape
    out.error = "memory file " + path.string() + ": " + e.what();
  }
}

}  // namespace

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
    : config_((config.validate(), config)),
      log_(log),
      memory_lock_(policy::soiam::lock_memory_file(config_.memory_path)),
      mode_(parse_soiam_mode(config.mode)) {
  pool_config_.soinn = config_.soinn;
  pool_config_.options = pool_options(config_.pool);
  if (const int torn = policy::remove_abandoned_temporaries(config_.memory_path))
    log_.warning("removed " + std::to_string(torn) + " temporary file(s) beside " + config_.memory_path +
                 ": saves killed half-way");
  const bool exists = std::filesystem::exists(config_.memory_path);
  pool_ = exists ? load_pool(pool_config_, config_.memory_path) : std::make_unique<DataPool>(pool_config_);
  admin_gid_ = admin_group_id(config_.admin_group);
  signal_fd_ = create_signal_fd({SIGTERM, SIGINT});
  last_save_attempt_ = monotonic_s();
  const LineServerConfig lines{"soiamd", config_.socket_path, config_.group, config_.clients, kMaxSoiamLineBytes};
  lines_ = std::make_unique<LineServer>(lines, log_, listen_fd,
                                        [this](Client& c, const std::string& line) { return handle(c, line); });
  log_.info("listening on " + (lines_->owns_socket_file() ? config_.socket_path : std::string("the socket passed by systemd")) +
            "; memory " + config_.memory_path + (exists ? " (loaded, " : " (new, ") + std::to_string(nodes(*pool_)) +
            " nodes); mode " + to_string(mode_));
}

SoiamServer::~SoiamServer() {
  lines_.reset();
  if (signal_fd_ >= 0) ::close(signal_fd_);
}

bool SoiamServer::run() {
  notify_service_manager("READY=1\nSTATUS=serving");
  while (!stopping_) {
    pollfd extra[] = {{signal_fd_, POLLIN, 0}, {loader_.fd(), POLLIN, 0}};
    lines_->serve(extra, kTickMs);
    if (extra[0].revents) handle_signals();
    if (extra[1].revents) loader_.finish();
    save_if_due();
  }
  notify_service_manager("STOPPING=1\nSTATUS=stopping: saving the memory");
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
    case SoiamCommand::kLearn:
      return learn();
    case SoiamCommand::kRecall:
      return recall();
    case SoiamCommand::kStats:
      return stats();
    case SoiamCommand::kSave:
      return save();
    case SoiamCommand::kLoad:
      return load(c);
    case SoiamCommand::kReset:
      pool_ = std::make_unique<DataPool>(pool_config_);
      unsaved_ = true;
      log_.info("memory reset by a client (uid " + std::to_string(c.uid) + ")");
      return {{"reset", true}};
    case SoiamCommand::kMode:
      return set_mode();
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
    networks[name] = {
        {"nodes", net.size()}, {"edges", net.edge_count()}, {"clusters", net.cluster_count()}, {"inputs", net.inputs_seen()}};
  }
  const policy::soiam::PoolOptions& o = pool_->options();
  const json pool = {{"undo_teacher_delay", o.undo_teacher_delay},
                     {"teacher_delay_steps", o.teacher_delay_steps},
                     {"recall", recall_method_name(o.recall)},
                     {"neighbours", o.neighbours},
                     {"command_key", command_key_name(o.command_key)}};
  return {{"mode", to_string(mode_)},        {"pool", pool},
          {"networks", std::move(networks)}, {"memory_file", config_.memory_path},
          {"unsaved_changes", unsaved_},     {"last_save_unix", last_save_unix_ > 0 ? json(last_save_unix_) : json(nullptr)}};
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

// The memory file is opened as the daemon, a file the client names as the client, both on
// the loader thread; the reply follows when it is done, the client's later requests waiting.
json SoiamServer::load(Client& c) {
  if (loading_) throw ProtocolError("busy", "another load is in progress; try again when it is answered");
  const bool own = request_.path.empty();
  const std::filesystem::path path = own ? config_.memory_path : request_.path;
  const Credentials who = own ? own_credentials() : peer_credentials(c.fd);
  const std::uint64_t ticket = lines_->defer(c);
  auto loaded = std::make_shared<Loaded>();
  loading_ = true;
  loader_.post([who, path, config = pool_config_, loaded] { load_file(who, path, config, *loaded); },
               [this, ticket, path, loaded] {
                 loading_ = false;
                 if (!loaded->pool) {
                   lines_->answer(ticket, error_line("bad_memory_file", loaded->error + "; the memory is unchanged"));
                   return;
                 }
                 pool_ = std::move(loaded->pool);
                 unsaved_ = path != config_.memory_path;
                 log_.info("memory loaded from " + path.string());
                 lines_->answer(ticket, ok_line({{"loaded", path.string()}}));
               });
  return nullptr;
}

json SoiamServer::set_mode() {
  if (request_.has_mode && request_.mode != mode_) {
    mode_ = request_.mode;
    log_.info(std::string("mode ") + to_string(mode_));
  }
  return {{"mode", to_string(mode_)}};
}

}  // namespace quadcrl::daemon
