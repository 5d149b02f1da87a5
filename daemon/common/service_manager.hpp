// What quadcrld and soiamd tell the service manager and take from it: readiness and status
// (sd_notify) and the listening socket of a .socket unit (socket activation). Built without
// libsystemd (QUADCRL_SYSTEMD=OFF) the notifications do nothing and no socket is passed.
// Thread-safe.
#pragma once

#include <string>

namespace quadcrl::daemon {

// "READY=1", "STATUS=…", "STOPPING=1", newline-separated; ignored outside systemd.
void notify_service_manager(const std::string& state);

// The listening socket systemd passed (a .socket unit), or -1; throws std::runtime_error
// if it passed several or something else, or if one was passed to a build without systemd.
int socket_from_systemd();

}  // namespace quadcrl::daemon
