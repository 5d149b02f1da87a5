// soiamd's server: one SOIAM data pool (policy/soiam/data_pool.hpp; its networks, whatever
// they are, are reported by name) served over a Unix
// socket (docs/protocol.md, "soiamd") from one thread — a poll() loop (daemon/common/line_server.hpp)
// over the socket, its clients and a signalfd (SIGTERM, SIGINT). The pool is loaded from the
// memory file at start (a damaged file is an error, never overwritten), saved atomically
// every save-every seconds when it changed, on a save request and on the way out; a failed
// save is logged and reported, the previous file stays, and serving goes on. A `load` opens
// its file as the client (daemon/common/credentials.hpp) and reads it on a thread of its own
// (daemon/common/work_queue.hpp): the loop serves on and answers the load when the thread is
// done — before any request that client sent after it.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "core/exclusive_lock.hpp"
#include "daemon/common/credentials.hpp"
#include "daemon/common/line_server.hpp"
#include "daemon/common/log.hpp"
#include "daemon/common/work_queue.hpp"
#include "daemon/soiamd/pool_options_cli.hpp"
#include "daemon/soiamd/soiam_protocol.hpp"
#include "policy/soiam/data_pool.hpp"

namespace quadcrl::daemon {

struct SoiamConfig {
  std::string socket_path;           // default: default_soiamd_socket()
  std::string memory_path;           // default: $STATE_DIRECTORY/memory.soim
  double save_every_s = 60;          // save this often when something changed (0: on request and at exit only)
  std::string mode = "both";         // learn | recall | both
  PoolChoice pool;                   // of a new memory (a loaded one keeps its own)
  policy::soiam::SoinnConfig soinn;  // of a new memory (a loaded one keeps its own)
  std::string group;                 // clients of this group may connect too (besides the daemon's user and root)
  std::string admin_group;           // its members may also shut soiamd down
  ClientLimits clients;
  std::string log_level = "info";

  void validate() const;  // throws std::invalid_argument
};

class SoiamServer {
 public:
  // Loads the memory file if it exists (throws std::runtime_error naming it if it is damaged
  // or of another shape) and listens: on `listen_fd` if >= 0 (systemd's), else on a socket
  // it creates.
  SoiamServer(const SoiamConfig& config, Log& log, int listen_fd);
  ~SoiamServer();

  // Serves until SIGTERM, SIGINT or a shutdown request, then saves if anything changed;
  // false if that last save failed (the memory file holds the previous save).
  bool run();

 private:
  using Client = LineServer::Client;

  nlohmann::json handle(Client& c, const std::string& line);
  nlohmann::json learn();
  nlohmann::json recall();
  nlohmann::json stats() const;
  nlohmann::json save();
  nlohmann::json load(Client& c);
  nlohmann::json set_mode();
  void save_memory();  // throws (std::system_error, …); the previous file stays
  void save_if_due();
  void handle_signals();

  SoiamConfig config_;
  Log& log_;
  ExclusiveLock memory_lock_;  // before the memory file or its temporaries are touched
  policy::soiam::PoolConfig pool_config_;
  std::unique_ptr<policy::soiam::DataPool> pool_;
  SoiamMode mode_;
  SoiamRequest request_;          // the request being served; reused (recall is the hot path)
  bool unsaved_ = false;          // the pool changed since it was loaded or saved
  double last_save_unix_ = 0;     // 0: not saved by this process
  double last_save_attempt_ = 0;  // monotonic s
  int signal_fd_ = -1;
  gid_t admin_gid_ = kNoGroup;
  std::unique_ptr<LineServer> lines_;
  bool stopping_ = false;
  bool loading_ = false;             // a load is in flight on loader_
  WorkQueue loader_{"soiamd-load"};  // last: its thread stops before what its work reaches
};

}  // namespace quadcrl::daemon
