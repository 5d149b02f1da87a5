// Naming one process across pid reuse, and the one liveness test of every room: a pid
// together with its start time (field 22 of /proc/<pid>/stat, clock ticks since boot) names
// one process for good, so a crashed segment creator, job process or daemon is told from a
// live one even after its pid was reused. Thread-safe; nothing is cached.
#pragma once

#include <sys/types.h>

#include <cstdint>

namespace quadcrl {

std::uint64_t process_start_ticks(pid_t pid);  // 0 if there is no such process
// Whether the process named by `pid` and `start_ticks` still runs.
bool process_alive(pid_t pid, std::uint64_t start_ticks);
// Whether any process has this pid (one of another user included). For names that carry a
// pid alone (a temporary file's suffix, `quadcrl train`'s segment): a reused pid reads as
// alive, which errs on the side of leaving a file alone.
bool pid_alive(pid_t pid);

}  // namespace quadcrl
