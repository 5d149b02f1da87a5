#include "faults/crash_point.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <type_traits>

namespace quadcrl::faults {

namespace {

// Trivially destructible on purpose: the first crash_point() may run under a lock that
// must not allocate, and a static with a destructor registers an atexit handler there,
// which callocs once glibc's first blocks of handlers are full.
struct Armed {
  std::optional<CrashPoint> point;
  long pass = 1;
  const char* once_file = nullptr;  // the environment's own string
};
static_assert(std::is_trivially_destructible_v<Armed>);

// A malformed variable is reported once and arms nothing: a typo must not pass for a crash
// that did not happen, so the message says what was ignored.
Armed read_environment() {
  Armed armed;
  const char* at = std::getenv("QUADCRL_CRASH_AT");
  if (at == nullptr || *at == '\0') return armed;
  const std::string_view value(at);
  const std::string_view name = value.substr(0, value.find(':'));
  long pass = 1;
  if (name.size() < value.size()) {
    const std::string_view count = value.substr(name.size() + 1);
    const auto [end, error] = std::from_chars(count.data(), count.data() + count.size(), pass);
    if (error != std::errc() || end != count.data() + count.size() || pass < 1) {
      std::fprintf(stderr, "QUADCRL_CRASH_AT=%s ignored: the pass count must be a positive integer\n", at);
      return armed;
    }
  }
  armed.point = crash_point_named(name);
  if (!armed.point) {
    std::fprintf(stderr, "QUADCRL_CRASH_AT=%s ignored: no crash point is named %.*s\n", at, static_cast<int>(name.size()), name.data());
    return armed;
  }
  armed.pass = pass;
  armed.once_file = std::getenv("QUADCRL_CRASH_ONCE");
  return armed;
}

const Armed& armed() {
  static const Armed value = read_environment();
  return value;
}

std::atomic<long> passes{0};

[[noreturn]] void die() {
  ::kill(::getpid(), SIGKILL);
  ::_exit(137);  // not reached: SIGKILL cannot be caught
}

}  // namespace

std::string_view crash_point_name(CrashPoint point) {
  for (const CrashPointName& entry : kCrashPoints) {
    if (entry.point == point) return entry.name;
  }
  return "unknown";
}

std::optional<CrashPoint> crash_point_named(std::string_view name) {
  for (const CrashPointName& entry : kCrashPoints) {
    if (entry.name == name) return entry.point;
  }
  return std::nullopt;
}

void crash_point(CrashPoint point) {
  const Armed& a = armed();
  if (!a.point || *a.point != point) return;
  if (passes.fetch_add(1, std::memory_order_relaxed) + 1 != a.pass) return;
  if (a.once_file != nullptr && *a.once_file != '\0') {
    const int fd = ::open(a.once_file, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0) return;  // another process died here already
    ::close(fd);
  }
  die();
}

}  // namespace quadcrl::faults
