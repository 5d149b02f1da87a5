// Naming one process across pid reuse: its pid together with its start time (field 22 of
// /proc/<pid>/stat, clock ticks since boot). Used to tell a crashed segment creator or job
// runner from a live one.
#pragma once

#include <sys/types.h>

#include <cstdint>

namespace quadcrl::shm {

std::uint64_t process_start_ticks(pid_t pid);  // 0 if there is no such process
bool process_alive(pid_t pid, std::uint64_t start_ticks);

}  // namespace quadcrl::shm
