#include "faults/crash_point.hpp"

#include <fcntl.h>
#include <signal.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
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
  const char* once_file = nullptr;                   // the environment's own string
  std::array<long, kCrashPoints.size()> stall_ms{};  // by the point's place in kCrashPoints
};
static_assert(std::is_trivially_destructible_v<Armed>);

// A malformed variable is reported once and arms nothing: a typo must not pass for a crash
// that did not happen, so the message says what was ignored.
// QUADCRL_STALL_AT's list into `armed`; all or nothing, like QUADCRL_CRASH_AT.
void read_stalls(Armed& armed) {
  const char* at = std::getenv("QUADCRL_STALL_AT");
  if (at == nullptr || *at == '\0') return;
  std::array<long, kCrashPoints.size()> stalls{};
  for (std::string_view rest(at);;) {
    const std::string_view entry = rest.substr(0, rest.find(','));
    const std::size_t colon = entry.find(':');
    const std::optional<CrashPoint> point = crash_point_named(entry.substr(0, colon));
    long ms = -1;
    if (colon != std::string_view::npos) {
      const std::string_view count = entry.substr(colon + 1);
      const auto [end, error] = std::from_chars(count.data(), count.data() + count.size(), ms);
      if (error != std::errc() || end != count.data() + count.size()) ms = -1;
    }
    if (!point || ms < 0 || ms > 600'000) {
      std::fprintf(stderr, "QUADCRL_STALL_AT=%s ignored: each entry must be <point>:<0..600000 ms> of a known point\n", at);
      return;
    }
    for (std::size_t k = 0; k < kCrashPoints.size(); ++k)
      if (kCrashPoints[k].point == *point) stalls[k] = ms;
    if (entry.size() == rest.size()) break;
    rest.remove_prefix(entry.size() + 1);  // an empty entry after a trailing comma is refused
  }
  armed.stall_ms = stalls;
}

Armed read_environment() {
  Armed armed;
  read_stalls(armed);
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
    std::fprintf(stderr, "QUADCRL_CRASH_AT=%s ignored: no crash point is named %.*s\n", at, static_cast<int>(name.size()),
                 name.data());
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

namespace {

void stall(const Armed& a, CrashPoint point) {
  for (std::size_t k = 0; k < kCrashPoints.size(); ++k)
    if (kCrashPoints[k].point == point && a.stall_ms[k] > 0) {
      const timespec pause{a.stall_ms[k] / 1000, (a.stall_ms[k] % 1000) * 1'000'000};
      ::nanosleep(&pause, nullptr);
    }
}

}  // namespace

void crash_point(CrashPoint point) {
  const Armed& a = armed();
  stall(a, point);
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
