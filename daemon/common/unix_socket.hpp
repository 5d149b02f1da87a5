// The address of a Unix stream socket at a path, for the daemons' listening sockets and
// their clients' connections.
#pragma once

#include <sys/un.h>

#include <string>

namespace quadcrl::daemon {

// Throws std::invalid_argument for an empty path or one too long for sun_path.
sockaddr_un socket_address(const std::string& path);

}  // namespace quadcrl::daemon
