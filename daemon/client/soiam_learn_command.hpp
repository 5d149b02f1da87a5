// `quadcrl soiam learn --demo FILE`: streams a recorded demonstration into soiamd, or with
// `--memory FILE` into a memory file here (created when missing, written atomically).
// `--skip N --max-samples M` learn a slice of it (the training stages of thesis Fig. 3.9).
#pragma once

#include <CLI/CLI.hpp>

namespace quadcrl::daemon {

// Adds `learn` to the `soiam` command group.
void add_soiam_learn_command(CLI::App& soiam);

}  // namespace quadcrl::daemon
