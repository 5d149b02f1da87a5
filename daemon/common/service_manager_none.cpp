// A build without libsystemd (QUADCRL_SYSTEMD=OFF): nothing to notify, no socket activation.
#include <cstdlib>
#include <stdexcept>

#include "daemon/common/service_manager.hpp"

namespace quadcrl::daemon {

void notify_service_manager(const std::string&) {}

int socket_from_systemd() {
  if (std::getenv("LISTEN_FDS") != nullptr)
    throw std::runtime_error("a socket was passed (LISTEN_FDS), but this build has no socket activation (QUADCRL_SYSTEMD=OFF)");
  return -1;
}

}  // namespace quadcrl::daemon
