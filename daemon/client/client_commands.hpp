// The client side of quadcrld: `quadcrl submit | status | list | watch | cancel | forget | checkpoint |
// shutdown | metrics`. Every command takes --socket and --json (the daemon's replies as JSON
// lines).
//
// Exit codes: 0 success; 1 the daemon cannot be reached, or the watched job failed or was
// cancelled; 2 bad input — options, or a request the daemon refused (bad_field, not_found,
// invalid_state, ...), with its message on stderr.
#pragma once

#include <CLI/CLI.hpp>

namespace quadcrl::daemon {

void add_client_commands(CLI::App& app);

}  // namespace quadcrl::daemon
