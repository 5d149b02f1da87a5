// The socket side that quadcrld and soiamd share: a Unix stream socket serving
// newline-delimited JSON requests (docs/protocol.md) to non-blocking clients, from one
// thread. It accepts only peers whose SO_PEERCRED user is the daemon's, root, or whose
// primary group is the allowed one; bounds each client's input line and unread output; and
// closes idle clients. The daemon owns the loop: it calls serve() with its own descriptors
// (a signalfd, pipes), acts on their events, and answers each complete line through the
// handler it gave at construction.
//
// Slow clients cannot starve the others (ClientLimits):
// - A request line must be complete within line_deadline_s of its first byte (of the
//   accept, for a client's first line); trickling bytes does not extend it. A client past
//   it gets a `timeout` error line and is closed.
// - Each uid (root and the daemon's own included) holds at most max_clients_per_uid
//   connections, so one user's connections leave room for the others.
// - A new client that finds its uid at its cap, or the table full, takes the place of the
//   client that has waited longest for a line (since the first byte of its unfinished line,
//   else since its last byte; blank lines do not count as lines) — evictable once it has
//   waited eviction_grace_s(), and only if it follows nothing and has no reply waiting;
//   among its own uid's clients when the uid is at its cap, else among all. That client gets
//   a `busy` error line and is closed; only when none is evictable does the new client get
//   `busy`. So one uid's tricklers neither lock out other users nor that uid's own next
//   request, and a busy reply cannot be starved by slow clients.
// - One descriptor is kept in reserve: when the process is out of descriptors (EMFILE,
//   ENFILE) it is closed to accept the new client, which gets `busy` and is closed, and is
//   then reserved again. The listening socket never stays readable unanswered (no busy loop).
//
// A request whose answer needs work that must not block the loop (a file read as the client,
// a save to disk) is answered later: the handler calls defer() and returns null, and the
// daemon calls answer() with the ticket once the work is done. Until then that client's
// later lines wait unread (its socket is not read), so its replies keep the order of its
// requests; it is neither idle nor evictable meanwhile.
//
// Not thread-safe: one thread owns a LineServer and everything it calls back.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/common/log.hpp"

namespace quadcrl::daemon {

// The daemons' --max-clients, --max-clients-per-uid, --idle-timeout and --line-deadline.
struct ClientLimits {
  int max_clients = 128;
  int max_clients_per_uid = 64;   // half the default table; more than max_clients means max_clients
  double idle_timeout_s = 600.0;  // a client silent this long (and following nothing) is closed
  double line_deadline_s = 10.0;  // to complete one request line, from its first byte

  void validate() const;  // throws std::invalid_argument naming the option
  // How long a client must have waited for a line before a new client may take its place.
  double eviction_grace_s() const;
};

struct LineServerConfig {
  std::string daemon;       // the daemon's name, for messages ("quadcrld")
  std::string socket_path;  // created 0660 unless systemd passes a socket
  std::string group;        // its members may connect too; empty: none
  ClientLimits limits;
  std::size_t max_line_bytes = 65536;  // a request line, newline excluded
};

class LineServer {
 public:
  struct Client {
    int fd = -1;
    uid_t uid = 0;
    std::string in, out;
    double last_active = 0;   // monotonic s
    double line_started = 0;  // when the line being received began (accept, for the first); < 0: none
    std::string following;    // what the client follows (quadcrld: a watched job); never idle then
    bool close_after_flush = false;
    bool input_ended = false;    // it half-closed: served what it follows, then closed
    bool dropped = false;        // it read too slowly: closed at the end of this serve(), sent nothing more
    std::uint64_t awaiting = 0;  // the ticket of its deferred reply; 0: none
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
  // Marks the client's current request as answered later; returns its ticket for answer().
  std::uint64_t defer(Client& client);
  // Sends a deferred reply (a whole line, newline included) and serves the lines its client
  // sent meanwhile. Returns false if the client is gone (the reply is dropped).
  bool answer(std::uint64_t ticket, const std::string& line);
  std::map<int, std::unique_ptr<Client>>& clients() { return clients_; }
  bool owns_socket_file() const { return own_socket_; }
  // New limits (the socket and the group stay as they were).
  void set_limits(const ClientLimits& limits);

 private:
  void accept_clients();
  bool accept_without_descriptors();
  void admit(int fd);
  Client* eviction_candidate(const uid_t* uid) const;
  bool peer_allowed(int fd, uid_t& uid) const;
  void read_client(Client& c);
  void write_client(Client& c);
  void serve_lines(Client& c);                           // the complete lines waiting in c.in, up to a deferred one
  bool handle_line(Client& c, const std::string& line);  // false for a blank line
  void drop_client(Client& c, const std::string& line);
  void close_client(int fd);
  void close_expired_clients();
  void reserve_descriptor();

  LineServerConfig config_;
  Log& log_;
  Handler handler_;
  int listen_fd_ = -1;
  bool own_socket_ = false;
  gid_t allowed_gid_ = static_cast<gid_t>(-1);
  int reserved_fd_ = -1;  // closed to accept a client when out of descriptors
  std::map<int, std::unique_ptr<Client>> clients_;
  std::map<uid_t, int> clients_of_uid_;
  std::vector<pollfd> poll_fds_;  // reused by serve()
  std::uint64_t next_ticket_ = 1;
};

}  // namespace quadcrl::daemon
