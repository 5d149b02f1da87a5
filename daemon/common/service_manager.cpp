#include "daemon/common/service_manager.hpp"

#include <sys/socket.h>
#include <systemd/sd-daemon.h>

#include <stdexcept>

namespace quadcrl::daemon {

void notify_service_manager(const std::string& state) { sd_notify(0, state.c_str()); }

int socket_from_systemd() {
  const int n = sd_listen_fds(1);
  if (n <= 0) return -1;
  if (n > 1) throw std::runtime_error("systemd passed " + std::to_string(n) + " sockets; expected one");
  if (sd_is_socket_unix(SD_LISTEN_FDS_START, SOCK_STREAM, 1, nullptr, 0) <= 0)
    throw std::runtime_error("the socket systemd passed is not a listening Unix stream socket");
  return SD_LISTEN_FDS_START;
}

}  // namespace quadcrl::daemon
