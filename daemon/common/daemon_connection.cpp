#include "daemon/common/daemon_connection.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "daemon/common/json_lines.hpp"
#include "daemon/common/unix_socket.hpp"

namespace quadcrl::daemon {

DaemonConnection::DaemonConnection(const std::string& socket_path, std::string daemon, const std::string& socket_variable)
    : socket_path_(socket_path), daemon_(std::move(daemon)) {
  const sockaddr_un a = socket_address(socket_path);
  fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0 || ::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0)
    throw std::runtime_error("cannot reach " + daemon_ + " at " + socket_path + ": " + std::strerror(errno) +
                             " (is it running? --socket or " + socket_variable + " name another socket)");
}

DaemonConnection::~DaemonConnection() {
  if (fd_ >= 0) ::close(fd_);
}

nlohmann::json DaemonConnection::request(nlohmann::json r) {
  r["v"] = kProtocolVersion;
  return request_line(r.dump() + "\n");
}

nlohmann::json DaemonConnection::request_line(std::string_view line) {
  for (std::size_t sent = 0; sent < line.size();) {
    const ssize_t n = ::send(fd_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) throw std::runtime_error(daemon_ + " at " + socket_path_ + " closed the connection");
    sent += static_cast<std::size_t>(n);
  }
  return next();
}

nlohmann::json DaemonConnection::next() {
  std::size_t end;
  while ((end = buffer_.find('\n')) == std::string::npos) {
    char chunk[65536];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n <= 0) throw std::runtime_error(daemon_ + " at " + socket_path_ + " closed the connection");
    buffer_.append(chunk, static_cast<std::size_t>(n));
    if (buffer_.size() > kMaxReplyBytes) throw std::runtime_error(daemon_ + " sent an over-long line");
  }
  const nlohmann::json reply = nlohmann::json::parse(std::string_view(buffer_).substr(0, end), nullptr, false);
  buffer_.erase(0, end + 1);
  if (reply.is_discarded() || !reply.is_object()) throw std::runtime_error(daemon_ + " sent a line that is not a JSON object");
  if (!reply.value("ok", false)) {
    const nlohmann::json error = reply.value("error", nlohmann::json::object());
    throw DaemonRefusal(error.value("code", "unknown"), error.value("message", "refused"));
  }
  return reply;
}

bool DaemonConnection::readable_within(int timeout_ms) {
  if (buffer_.find('\n') != std::string::npos) return true;
  pollfd p{fd_, POLLIN, 0};
  return ::poll(&p, 1, timeout_ms) > 0;
}

}  // namespace quadcrl::daemon
