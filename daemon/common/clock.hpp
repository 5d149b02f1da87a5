// The daemons' and the client's clocks, in seconds as doubles: monotonic for timeouts,
// rates and ETAs; the wall clock for what is shown or stored as a date.
#pragma once

#include <chrono>

namespace quadcrl::daemon {

inline double monotonic_s() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }
inline double wall_clock_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

}  // namespace quadcrl::daemon
