// The start-up steps quadcrld and soiamd share: their command line, the
// signalfd their event loops read, and the exit codes of a daemon's main body.
#pragma once

#include <functional>
#include <initializer_list>
#include <string>

#include <CLI/CLI.hpp>

#include "daemon/common/line_server.hpp"
#include "daemon/common/log.hpp"
#include "daemon/common/service_manager.hpp"

namespace quadcrl::daemon {

// Blocks `signals` plus `also_blocked` (inherited blocked by children: a signal sent before
// a child installs its handler waits instead of killing it) and returns a non-blocking,
// close-on-exec signalfd for `signals`. Throws std::system_error.
int create_signal_fd(std::initializer_list<int> signals, std::initializer_list<int> also_blocked = {});

// Adds --max-clients, --max-clients-per-uid, --idle-timeout and --line-deadline.
void add_client_limit_options(CLI::App& app, ClientLimits& limits);

// Parses a daemon's command line: --help prints and exits 0; bad options throw
// std::invalid_argument (the daemons' exit code 2).
void parse_daemon_command_line(CLI::App& app, int argc, char** argv);

// Runs a daemon's main body with umask 027 (nothing it creates is open to other users) and
// turns what it throws into the daemons' exit codes, logged:
// std::invalid_argument 2 (bad options or configuration), any other exception 1 (also told
// to systemd as STATUS=failed). Otherwise returns what `body` returns.
int run_daemon(const std::string& daemon, const Log& log, const std::function<int()>& body);

}  // namespace quadcrl::daemon
