#include "daemon/quadcrld/job_segments.hpp"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string_view>
#include <system_error>

#include "core/process_identity.hpp"
#include "shm/parameter_store.hpp"

namespace quadcrl::daemon {

namespace {

constexpr std::string_view kPrefix = "quadcrl.d";  // ParameterStore's "quadcrl." + our "d"

struct DaemonIdentity {
  pid_t pid = 0;
  std::optional<std::uint64_t> start_ticks;
};

// Reads one number and the '-' after it from the front of `rest`.
template <class Number>
std::optional<Number> take_number(std::string_view& rest) {
  Number value{};
  const auto [end, error] = std::from_chars(rest.data(), rest.data() + rest.size(), value);
  if (error != std::errc() || end == rest.data() + rest.size() || *end != '-') return std::nullopt;
  rest.remove_prefix(static_cast<std::size_t>(end - rest.data()) + 1);
  return value;
}

// The daemon named by a segment file name, if it is one of a daemon's job segments.
std::optional<DaemonIdentity> creator_daemon(std::string_view file) {
  if (!file.starts_with(kPrefix)) return std::nullopt;
  std::string_view rest = file.substr(kPrefix.size());
  const std::optional<pid_t> pid = take_number<pid_t>(rest);
  if (!pid || *pid <= 0) return std::nullopt;
  return DaemonIdentity{*pid, take_number<std::uint64_t>(rest)};
}

bool alive(const DaemonIdentity& d) {
  if (d.start_ticks) return process_alive(d.pid, *d.start_ticks);
  return pid_alive(d.pid);
}

}  // namespace

std::string job_store_name(const std::string& job, int start) {
  static const std::string daemon = [] {
    std::string name = "d";  // appended piece by piece: GCC 12 warns (-Wrestrict) on "d" + string
    name += std::to_string(::getpid());
    name += '-';
    name += std::to_string(process_start_ticks(::getpid()));
    return name + '-';
  }();
  return daemon + job + "-" + std::to_string(start);
}

std::vector<std::string> remove_segments_of_dead_daemons() {
  std::vector<std::string> removed;
  std::error_code error;
  for (const auto& entry : std::filesystem::directory_iterator("/dev/shm", error)) {
    const std::string file = entry.path().filename();
    const std::optional<DaemonIdentity> daemon = creator_daemon(file);
    if (!daemon || alive(*daemon)) continue;
    try {
      if (shm::ParameterStore::remove(file.substr(std::string_view("quadcrl.").size()))) removed.push_back(file);
    } catch (const std::invalid_argument&) {
      // not a name a daemon gives its jobs' stores
    }
  }
  return removed;
}

}  // namespace quadcrl::daemon
