// Where the job runner and its parts send a line for the job's log (a warning, a respawn):
// the terminal for `quadcrl train`, DIR/log under the daemon. Called on the runner's thread.
#pragma once

#include <functional>
#include <string>

namespace quadcrl::workers {

using LogLine = std::function<void(const std::string&)>;

}  // namespace quadcrl::workers
