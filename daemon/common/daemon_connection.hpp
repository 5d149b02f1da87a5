// The client side of a daemon's socket (quadcrld or soiamd): one connection that sends
// request lines and reads reply lines (daemon/common/json_lines.hpp).
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace quadcrl::daemon {

// A request the daemon answered with {"ok": false}: an std::invalid_argument (exit code 2).
struct DaemonRefusal : std::invalid_argument {
  DaemonRefusal(const std::string& code, const std::string& message)
      : std::invalid_argument(message + " [" + code + "]"), code(code) {}
  std::string code;
};

// One connection to quadcrld or soiamd. Not thread-safe.
class DaemonConnection {
 public:
  // Throws std::runtime_error naming the daemon and the socket when nothing answers there
  // (`socket_variable`: the environment variable that names another socket).
  explicit DaemonConnection(const std::string& socket_path, std::string daemon = "quadcrld",
                            const std::string& socket_variable = "QUADCRL_SOCKET");
  ~DaemonConnection();
  DaemonConnection(const DaemonConnection&) = delete;
  DaemonConnection& operator=(const DaemonConnection&) = delete;

  // Sends one request ("v" is added) and returns the reply; throws DaemonRefusal.
  nlohmann::json request(nlohmann::json request);
  // Sends one ready request line (newline included) and returns the reply; throws DaemonRefusal.
  nlohmann::json request_line(std::string_view line);
  // The next line the daemon sends (after watch); throws DaemonRefusal or std::runtime_error
  // when the daemon closes the connection.
  nlohmann::json next();
  // Whether a line (or the start of one, or the connection's end) is there to read within
  // `timeout_ms`, so that a caller can do other things between a watch's events.
  bool readable_within(int timeout_ms);

 private:
  int fd_ = -1;
  static constexpr std::size_t kMaxReplyBytes = 4 << 20;  // a reply line longer than this is refused (a daemon sends no more)
  std::string socket_path_, daemon_, buffer_;
};

}  // namespace quadcrl::daemon
