// The one clock of every room: CLOCK_MONOTONIC (what std::chrono::steady_clock reads on
// Linux) for timeouts, rates, heartbeats and ETAs — the same across the processes of a
// machine, so a heartbeat one process writes is compared in another — and the wall clock
// only for what is shown or stored as a date. Thread-safe; nothing allocates.
#pragma once

#include <time.h>

#include <chrono>
#include <cstdint>

namespace quadcrl {

using SteadyClock = std::chrono::steady_clock;

inline std::int64_t monotonic_ns() {
  timespec t{};
  ::clock_gettime(CLOCK_MONOTONIC, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec;
}

inline double monotonic_s() { return static_cast<double>(monotonic_ns()) * 1e-9; }

inline double wall_clock_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

inline double seconds_since(SteadyClock::time_point start) {
  return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

}  // namespace quadcrl
