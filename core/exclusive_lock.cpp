#include "core/exclusive_lock.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <optional>
#include <system_error>

namespace quadcrl {

namespace {

struct flock whole_file(short type) {
  struct flock lock {};
  lock.l_type = type;
  lock.l_whence = SEEK_SET;  // l_start = l_len = 0: the whole file, however long
  return lock;
}

// Takes the lock (none returned), or returns the pid of the process that holds it (0: one in
// another pid namespace). A holder that lets go between the refusal and the question is
// asked again.
std::optional<pid_t> lock_or_holder(int fd, const std::filesystem::path& file) {
  for (;;) {
    struct flock lock = whole_file(F_WRLCK);
    if (::fcntl(fd, F_SETLK, &lock) == 0) return std::nullopt;
    if (errno != EACCES && errno != EAGAIN) throw std::system_error(errno, std::generic_category(), "lock " + file.string());
    struct flock holder = whole_file(F_WRLCK);
    if (::fcntl(fd, F_GETLK, &holder) != 0)
      throw std::system_error(errno, std::generic_category(), "ask who locks " + file.string());
    if (holder.l_type != F_UNLCK) return holder.l_pid;
  }
}

}  // namespace

ResourceInUse::ResourceInUse(const std::string& what, pid_t holder, const std::string& hint)
    : std::runtime_error(what + " is in use by " +
                         (holder > 0 ? "pid " + std::to_string(holder) : std::string("a process in another pid namespace")) +
                         "; " + hint),
      holder_(holder) {}

ExclusiveLock::ExclusiveLock(const std::filesystem::path& lock_file, const std::string& what, const std::string& hint)
    : fd_(::open(lock_file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0600)) {
  if (fd_ < 0) throw std::system_error(errno, std::generic_category(), "open the lock file " + lock_file.string());
  try {
    if (const std::optional<pid_t> holder = lock_or_holder(fd_, lock_file)) throw ResourceInUse(what, *holder, hint);
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

ExclusiveLock::~ExclusiveLock() { ::close(fd_); }

}  // namespace quadcrl
