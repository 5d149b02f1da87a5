// `quadcrl dashboard [--port 8080] [--socket S]`: serves the live dashboard on 127.0.0.1
// (dashboard_server.hpp) until SIGINT or SIGTERM, after printing its URL with the run's token.
#pragma once

#include <CLI/CLI.hpp>

namespace quadcrl::daemon {

void add_dashboard_command(CLI::App& app);

}  // namespace quadcrl::daemon
