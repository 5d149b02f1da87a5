// One writer at a time for a resource that outlives a process — a daemon's state directory, a
// SOIAM memory file: a POSIX record lock (fcntl F_SETLK) on a lock file beside it, held for the
// life of the object. Such a lock belongs to the process that took it, not to the copies of its
// descriptor: a forked child (a job process, a worker) does not hold it, and the kernel drops it
// when its holder dies, by kill -9 too. The lock file itself stays (removing it would race
// with the next taker). A process must not open a lock file twice: closing either descriptor
// drops the lock. Not thread-safe.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace quadcrl {

// Another process holds the lock: "<what> is in use by pid N; <hint>".
class ResourceInUse : public std::runtime_error {
 public:
  ResourceInUse(const std::string& what, pid_t holder, const std::string& hint);
  pid_t holder() const { return holder_; }  // 0: a process in another pid namespace

 private:
  pid_t holder_;
};

class ExclusiveLock {
 public:
  // Takes the lock on `lock_file` (created 0600 if missing) for `what` (as the error names it:
  // "the state directory /var/lib/quadcrl"; `hint` says what to do). Throws ResourceInUse if
  // another process holds it, std::system_error if the file cannot be opened or locked.
  ExclusiveLock(const std::filesystem::path& lock_file, const std::string& what, const std::string& hint);
  ~ExclusiveLock();
  ExclusiveLock(const ExclusiveLock&) = delete;
  ExclusiveLock& operator=(const ExclusiveLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace quadcrl
