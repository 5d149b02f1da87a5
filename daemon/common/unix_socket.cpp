#include "daemon/common/unix_socket.hpp"

#include <sys/socket.h>

#include <stdexcept>

namespace quadcrl::daemon {

sockaddr_un socket_address(const std::string& path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof a.sun_path)
    throw std::invalid_argument("socket path '" + path + "' is empty or too long");
  path.copy(a.sun_path, path.size());
  return a;
}

}  // namespace quadcrl::daemon
