// The socket side that quadcrld and soiamd share: a Unix stream socket serving
// newline-delimited JSON requests (docs/protocol.md) to non-blocking clients, from one
// thread. It accepts only peers whose SO_PEERCRED user is the daemon's, root, or whose
// primary group is the allowed one; refuses clients beyond the limit; bounds each client's
// input line and unread output; and closes idle clients. The daemon owns the loop: it calls
// serve() with its own descriptors (a signalfd, pipes), acts on their events, and answers
// each complete line through the handler it gave at construction.
//
// Not thread-safe: one thread owns a LineServer and everything it calls back.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/common/log.hpp"

namespace quadcrl::daemon {

struct LineServerConfig {
  std::string daemon;       // the daemon's name, for messages ("quadcrld")
  std::string socket_path;  // created 0660 unless systemd passes a socket
  std::string group;        // its members may connect too; empty: none
  int max_clients = 128;
  double idle_timeout_s = 600.0;       // a client silent this long (and following nothing) is closed
  std::size_t max_line_bytes = 65536;  // a request line, newline excluded
};

class LineServer {
 public:
  struct Client {
    int fd = -1;
    uid_t uid = 0;
    std::string in, out;
    double last_active = 0;  // monotonic s
    std::string following;   // what the client follows (quadcrld: a watched job); never idle then
    bool close_after_flush = false;
  };
  // Answers one request line: the reply body (sent as {"ok": true, ...}), or null for no
  // reply. A ProtocolError becomes its error line, any other exception an "internal" one.
  using Handler = std::function<nlohmann::json(Client& client, const std::string& line)>;

  // `listen_fd` >= 0: a listening socket passed by systemd (made non-blocking); otherwise
  // one is created at config.socket_path, replacing a stale socket file (throws
  // std::runtime_error if another daemon answers there, std::system_error on OS errors,
  // std::invalid_argument for an unknown group or a bad path).
  LineServer(const LineServerConfig& config, Log& log, int listen_fd, Handler handler);
  ~LineServer();  // closes the clients and the socket; removes a socket file it created
  LineServer(const LineServer&) = delete;
  LineServer& operator=(const LineServer&) = delete;

  // Waits up to timeout_ms for `extra` descriptors (their revents are set), new clients and
  // client input; serves what arrived and closes idle clients. EINTR is not an error.
  void serve(std::span<pollfd> extra, int timeout_ms);
  // Queues a line (newline included) for the client; a client with more than 4 MiB unread
  // is dropped instead.
  void send(Client& client, const std::string& line);
  std::map<int, std::unique_ptr<Client>>& clients() { return clients_; }
  bool owns_socket_file() const { return own_socket_; }
  // New limits (the socket and the group stay as they were).
  void set_limits(int max_clients, double idle_timeout_s);

 private:
  void accept_clients();
  bool peer_allowed(int fd, uid_t& uid) const;
  void read_client(Client& c);
  void write_client(Client& c);
  void handle_line(Client& c, const std::string& line);
  void close_client(int fd);
  void close_idle_clients();

  LineServerConfig config_;
  Log& log_;
  Handler handler_;
  int listen_fd_ = -1;
  bool own_socket_ = false;
  gid_t allowed_gid_ = static_cast<gid_t>(-1);
  std::map<int, std::unique_ptr<Client>> clients_;
  std::vector<pollfd> poll_fds_;  // reused by serve()
};

}  // namespace quadcrl::daemon
