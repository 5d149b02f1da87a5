// `quadcrl train`: trains a policy in this process and writes checkpoints and metrics.csv.
#pragma once

#include <CLI/CLI.hpp>

namespace quadcrl::daemon {

void add_train_command(CLI::App& app);

}  // namespace quadcrl::daemon
