// `quadcrl eval`: flies a checkpoint's policy (mean action) through several episodes and
// prints the flight metrics' mean and worst (quadcopter tasks) or returns (cartpole).
#pragma once

#include <CLI/CLI.hpp>

namespace quadcrl::daemon {

void add_eval_command(CLI::App& app);

}  // namespace quadcrl::daemon
