// `quadcrl demo record`: a pilot (scripted, or a human with a game pad) flies hover
// demonstrations through the AR.Drone command interface; the state–command pairs go to a
// CSV file (workers/demos/demonstration.hpp) for `quadcrl soiam learn`.
#pragma once

#include <CLI/CLI.hpp>

namespace quadcrl::daemon {

void add_demo_command(CLI::App& app);

}  // namespace quadcrl::daemon
