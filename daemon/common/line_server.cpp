#include "daemon/common/line_server.hpp"

#include <fcntl.h>
#include <grp.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "core/clock.hpp"
#include "daemon/common/credentials.hpp"
#include "daemon/common/json_lines.hpp"
#include "daemon/common/unix_socket.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::size_t kMaxOutputBytes = 4 << 20;  // a client reading slower than this is dropped

[[noreturn]] void throw_errno(const std::string& what) { throw std::system_error(errno, std::generic_category(), what); }

// A socket file left by a daemon that died is replaced; one that answers is refused.
void remove_stale_socket(const std::string& path, const std::string& daemon) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) return;
  if (!S_ISSOCK(st.st_mode)) throw std::runtime_error(path + " exists and is not a socket");
  const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  const sockaddr_un a = socket_address(path);
  const bool answered = ::connect(probe, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
  ::close(probe);
  if (answered) throw std::runtime_error("another " + daemon + " is listening on " + path);
  ::unlink(path.c_str());
}

int create_listen_socket(const std::string& path, const std::string& daemon) {
  const sockaddr_un a = socket_address(path);
  if (const std::filesystem::path dir = std::filesystem::path(path).parent_path(); !dir.empty())
    std::filesystem::create_directories(dir);
  remove_stale_socket(path, daemon);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) throw_errno("socket");
  const mode_t old_mask = ::umask(0117);  // created 0660, no window with wider permissions
  const int bound = ::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a);
  ::umask(old_mask);
  if (bound != 0 || ::listen(fd, 64) != 0) {
    const int e = errno;
    ::close(fd);
    throw std::system_error(e, std::generic_category(), "listen on " + path);
  }
  return fd;
}

// Sends one line to a client about to be closed (best effort: it may not read).
void send_and_close(int fd, const std::string& line) {
  [[maybe_unused]] const ssize_t n = ::send(fd, line.data(), line.size(), MSG_NOSIGNAL);
  ::close(fd);
}

std::string seconds_text(double s) {
  std::ostringstream out;
  out << s << " s";
  return out.str();
}

// Since when a client has been waiting to complete a request: the first byte of its
// unfinished line (the accept, for its first), else its last byte.
double waiting_since(const LineServer::Client& c) { return c.line_started >= 0 ? c.line_started : c.last_active; }

}  // namespace

void ClientLimits::validate() const {
  if (max_clients < 1 || max_clients > 10000) throw std::invalid_argument("max-clients must be in [1, 10000]");
  if (max_clients_per_uid < 1 || max_clients_per_uid > 10000)
    throw std::invalid_argument("max-clients-per-uid must be in [1, 10000]");
  if (!(idle_timeout_s > 0 && idle_timeout_s <= 1e6)) throw std::invalid_argument("idle-timeout must be in (0, 10^6] s");
  if (!(line_deadline_s > 0 && line_deadline_s <= 1e6)) throw std::invalid_argument("line-deadline must be in (0, 10^6] s");
}

// Long enough for a client just accepted, or just answered, to send its next line.
double ClientLimits::eviction_grace_s() const { return std::min(1.0, line_deadline_s / 4); }

LineServer::LineServer(const LineServerConfig& config, Log& log, int listen_fd, Handler handler)
    : config_(config), log_(log), handler_(std::move(handler)) {
  if (!config_.group.empty()) {
    const group* g = ::getgrnam(config_.group.c_str());
    if (!g) throw std::invalid_argument("group '" + config_.group + "' does not exist");
    allowed_gid_ = g->gr_gid;
  }
  ::signal(SIGPIPE, SIG_IGN);
  if (listen_fd >= 0) {
    listen_fd_ = listen_fd;
    ::fcntl(listen_fd_, F_SETFL, ::fcntl(listen_fd_, F_GETFL) | O_NONBLOCK);
  } else {
    listen_fd_ = create_listen_socket(config_.socket_path, config_.daemon);
    own_socket_ = true;
  }
  reserve_descriptor();
}

LineServer::~LineServer() {
  for (auto& [fd, c] : clients_) ::close(fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (reserved_fd_ >= 0) ::close(reserved_fd_);
  if (own_socket_) ::unlink(config_.socket_path.c_str());
}

void LineServer::set_limits(const ClientLimits& limits) { config_.limits = limits; }

void LineServer::reserve_descriptor() {
  if (reserved_fd_ < 0) reserved_fd_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
}

void LineServer::serve(std::span<pollfd> extra, int timeout_ms) {
  poll_fds_.assign(extra.begin(), extra.end());
  poll_fds_.push_back({listen_fd_, POLLIN, 0});
  for (auto& [fd, c] : clients_)
    poll_fds_.push_back(
        {fd, static_cast<short>((c->input_ended || c->awaiting ? 0 : POLLIN) | (c->out.empty() ? 0 : POLLOUT)), 0});
  if (::poll(poll_fds_.data(), poll_fds_.size(), timeout_ms) < 0) {
    if (errno != EINTR) throw_errno("poll");
    for (pollfd& p : poll_fds_) p.revents = 0;
  }
  for (std::size_t k = 0; k < extra.size(); ++k) extra[k].revents = poll_fds_[k].revents;
  if (poll_fds_[extra.size()].revents & POLLIN) accept_clients();
  for (std::size_t k = extra.size() + 1; k < poll_fds_.size(); ++k) {
    const auto it = clients_.find(poll_fds_[k].fd);
    if (it == clients_.end()) continue;
    Client& c = *it->second;
    if (c.input_ended && (poll_fds_[k].revents & (POLLHUP | POLLERR))) {  // gone altogether: nobody to serve
      close_client(c.fd);
      continue;
    }
    if (poll_fds_[k].revents & (POLLIN | POLLHUP | POLLERR)) read_client(c);
    if (clients_.count(poll_fds_[k].fd) && (poll_fds_[k].revents & POLLOUT)) write_client(c);
  }
  close_expired_clients();
}

void LineServer::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd >= 0)
      admit(fd);
    else if (errno == EMFILE || errno == ENFILE) {
      if (!accept_without_descriptors()) return;
    } else if (errno != ECONNABORTED && errno != EINTR)
      return;  // EAGAIN: no more
  }
}

// Out of descriptors: the reserved one makes room to accept a waiting client and tell it
// `busy`, so that the listening socket does not stay readable (poll would not wait).
bool LineServer::accept_without_descriptors() {
  if (reserved_fd_ < 0) return false;
  ::close(reserved_fd_);
  reserved_fd_ = -1;
  const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
  if (fd >= 0) send_and_close(fd, error_line("busy", config_.daemon + " is out of file descriptors; try again later"));
  reserve_descriptor();
  return fd >= 0;
}

void LineServer::admit(int fd) {
  uid_t uid = 0;
  if (!peer_allowed(fd, uid)) {
    log_.warning("refused a client of uid " + std::to_string(uid) + " (not the daemon's user, root or the allowed group)");
    send_and_close(fd, error_line("forbidden", "this user may not use " + config_.daemon));
    return;
  }
  const ClientLimits& limits = config_.limits;
  const auto held = clients_of_uid_.find(uid);
  const bool uid_full = held != clients_of_uid_.end() && held->second >= std::min(limits.max_clients_per_uid, limits.max_clients);
  if (uid_full || static_cast<int>(clients_.size()) >= limits.max_clients) {
    Client* victim = eviction_candidate(uid_full ? &uid : nullptr);
    if (!victim) {
      send_and_close(fd, error_line("busy", uid_full ? "too many clients of this user; try again later"
                                                     : "too many clients; try again later"));
      return;
    }
    log_.info("closed a client of uid " + std::to_string(victim->uid) + " that had waited " +
              seconds_text(monotonic_s() - waiting_since(*victim)) + " for a line, to make room for a client of uid " +
              std::to_string(uid));
    drop_client(*victim,
                error_line("busy", "closed to make room for another client: this one was idle or sending its line slowly"));
  }
  auto c = std::make_unique<Client>();
  c->fd = fd;
  c->uid = uid;
  c->last_active = c->line_started = monotonic_s();
  clients_[fd] = std::move(c);
  ++clients_of_uid_[uid];
}

// The client that has waited longest for a line, among those of `uid` (all if null), if it
// has waited the grace, follows nothing and has no reply waiting; else null.
LineServer::Client* LineServer::eviction_candidate(const uid_t* uid) const {
  const double latest = monotonic_s() - config_.limits.eviction_grace_s();
  Client* oldest = nullptr;
  for (const auto& [fd, c] : clients_) {
    if ((uid && c->uid != *uid) || !c->following.empty() || c->awaiting || !c->out.empty() || c->close_after_flush) continue;
    if (waiting_since(*c) <= latest && (!oldest || waiting_since(*c) < waiting_since(*oldest))) oldest = c.get();
  }
  return oldest;
}

// The allowed group counts whether it is the peer's primary group or one of its others.
bool LineServer::peer_allowed(int fd, uid_t& uid) const {
  ucred peer{};
  socklen_t size = sizeof peer;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &peer, &size) != 0) return false;
  uid = peer.uid;
  if (peer.uid == ::geteuid() || peer.uid == 0) return true;
  if (allowed_gid_ == static_cast<gid_t>(-1)) return false;
  try {
    return peer_credentials(fd).in_group(allowed_gid_);
  } catch (const std::system_error&) {
    return false;  // the peer is gone
  }
}

// At most kReadsPerServe reads per client and serve(), so that one client that keeps sending
// cannot starve the others, the signals and the daemon's ticks. On end of input the replies
// already queued are still sent (a client may half-close after its last request). A line's
// deadline runs from its first byte; blank lines do not end it.
void LineServer::read_client(Client& c) {
  constexpr int kReadsPerServe = 8;
  char buffer[16384];
  for (int reads = 0; reads < kReadsPerServe; ++reads) {
    const ssize_t n = ::recv(c.fd, buffer, sizeof buffer, 0);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) break;
    if (n < 0) {
      close_client(c.fd);
      return;
    }
    if (n == 0) {
      // A half-close after the last request: its replies are still sent (a deferred one
      // included), and what it follows (a watched job) to the end.
      c.input_ended = true;
      c.close_after_flush = c.following.empty() && !c.awaiting;
      break;
    }
    if (c.close_after_flush) continue;  // discard what follows a refused line
    c.in.append(buffer, static_cast<std::size_t>(n));
    c.last_active = monotonic_s();
    if (c.line_started < 0) c.line_started = c.last_active;
    if (c.awaiting) continue;  // woken by a hang-up: its lines wait for the deferred reply
    serve_lines(c);
    if (c.awaiting) break;
  }
  write_client(c);
}

// A deferred request stops the lines after it: they are served once it is answered.
void LineServer::serve_lines(Client& c) {
  std::size_t start = 0;
  bool requested = false;
  for (std::size_t end = c.in.find('\n'); !c.close_after_flush && !c.awaiting && end != std::string::npos;
       end = c.in.find('\n', start)) {
    if (end - start > config_.max_line_bytes) break;  // refused below, complete or not
    requested |= handle_line(c, c.in.substr(start, end - start));
    start = end + 1;
  }
  c.in.erase(0, start);
  if (requested) c.line_started = c.in.empty() ? -1 : monotonic_s();
  const std::size_t line_bytes = std::min(c.in.find('\n'), c.in.size());
  if (!c.close_after_flush && line_bytes > config_.max_line_bytes) {
    send(c, error_line("line_too_long",
                       "a request line is at most " + std::to_string(config_.max_line_bytes) + " bytes; closing the connection"));
    c.in.clear();
    c.close_after_flush = true;
  }
}

std::uint64_t LineServer::defer(Client& c) { return c.awaiting = next_ticket_++; }

bool LineServer::answer(std::uint64_t ticket, const std::string& line) {
  for (auto& [fd, c] : clients_) {
    if (c->awaiting != ticket) continue;
    send(*c, line);
    c->awaiting = 0;
    c->last_active = monotonic_s();
    serve_lines(*c);
    if (c->input_ended && c->following.empty() && !c->awaiting) c->close_after_flush = true;
    write_client(*c);  // may close it
    return true;
  }
  return false;
}

void LineServer::write_client(Client& c) {
  while (!c.out.empty()) {
    const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return;
    if (n <= 0) break;
    c.out.erase(0, static_cast<std::size_t>(n));
  }
  if (c.out.empty() && !c.close_after_flush) return;
  close_client(c.fd);
}

void LineServer::send(Client& c, const std::string& line) {
  if (c.dropped) return;
  if (c.out.size() + line.size() > kMaxOutputBytes) {
    log_.warning("dropped a client that reads too slowly (" + std::to_string(c.out.size()) + " bytes unread)");
    c.out.clear();
    c.dropped = true;  // closed by close_expired_clients: a caller may still hold it
    return;
  }
  c.out += line;
}

bool LineServer::handle_line(Client& c, const std::string& line) {
  if (line.find_first_not_of(" \t\r") == std::string::npos) return false;
  try {
    const nlohmann::json reply = handler_(c, line);
    if (!reply.is_null()) send(c, ok_line(reply));
  } catch (const ProtocolError& e) {
    send(c, error_line(e.code, e.what()));
  } catch (const std::exception& e) {
    log_.error(std::string("request failed: ") + e.what());
    send(c, error_line("internal", e.what()));
  }
  return true;
}

// Tells a client why it is closed, as far as its socket takes it at once, and closes it.
void LineServer::drop_client(Client& c, const std::string& line) {
  c.out += line;
  [[maybe_unused]] const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL);
  close_client(c.fd);
}

void LineServer::close_client(int fd) {
  const auto it = clients_.find(fd);
  if (--clients_of_uid_[it->second->uid] == 0) clients_of_uid_.erase(it->second->uid);
  ::close(fd);
  clients_.erase(it);
}

void LineServer::close_expired_clients() {
  const double now = monotonic_s();
  const ClientLimits& limits = config_.limits;
  std::vector<int> idle, late;
  for (auto& [fd, c] : clients_) {
    if (c->awaiting && !c->dropped) continue;                   // its lines wait for the reply, not the client
    const bool ended = c->input_ended && c->following.empty();  // half-closed, following nothing
    const bool line_late = c->line_started >= 0 && now - c->line_started > limits.line_deadline_s;
    const bool silent = c->following.empty() && c->out.empty() && now - c->last_active > limits.idle_timeout_s;
    if (c->dropped || (ended && c->out.empty()) || (!ended && !line_late && silent))
      idle.push_back(fd);
    else if (ended)
      c->close_after_flush = true;  // once its replies are out
    else if (line_late)
      late.push_back(fd);
  }
  for (int fd : idle) close_client(fd);
  for (int fd : late)
    drop_client(*clients_.at(fd),
                error_line("timeout", "a request line must be complete within " + seconds_text(limits.line_deadline_s) +
                                          " of its first byte; closing the connection"));
}

}  // namespace quadcrl::daemon
