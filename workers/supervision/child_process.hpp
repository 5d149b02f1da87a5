// Forking the job runner's helper processes (rollout workers, evaluations): the child runs
// one function and leaves with _exit, so it never runs the parent's destructors — the
// shared-memory segment, the open files and every other resource stay the runner's alone.
//
// A child ignores SIGINT (Ctrl-C reaches the runner, which stops it), takes SIGTERM's
// default action and is killed when the runner dies, so none outlives a killed job.
// Call from a single-threaded process, or make sure no other thread holds a lock the
// child's function needs (the child inherits only the calling thread).
#pragma once

#include <sys/types.h>

#include <functional>
#include <string>

namespace quadcrl::workers {

// Forks; the child runs `body` and exits with its return value (1 if it throws). Returns the
// child's pid. Throws std::system_error naming `what` when fork fails.
pid_t fork_child(const std::function<int()>& body, const std::string& what);

// "exited with code N" or "killed by signal N", from a waitpid status.
std::string describe_exit(int status);

}  // namespace quadcrl::workers
