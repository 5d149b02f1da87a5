// The shared-memory segments of quadcrld's job processes (shm/parameter_store.hpp), named
// after the daemon that started the job: "quadcrl.d<pid>-<start ticks>-<job>-<start>". A job
// process removes its segment when it ends; one killed cannot, so the daemon removes it when
// it reaps the process, and at start those of daemons that are gone (a daemon killed with its
// job processes). The daemon's start time in the name tells a dead daemon from a live one
// that got its pid, as shm/process_identity.hpp does for the segment's creator.
#pragma once

#include <string>
#include <vector>

namespace quadcrl::daemon {

// The store name (ParameterStore's job id) of `job`'s `start`-th start under this daemon.
std::string job_store_name(const std::string& job, int start);

// Removes the job segments in /dev/shm whose daemon no longer runs; returns their names.
// Names without a start time (daemons before it was added) count as dead when the pid is.
std::vector<std::string> remove_segments_of_dead_daemons();

}  // namespace quadcrl::daemon
