#include "daemon/common/log.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <stdexcept>
#include <system_error>

namespace quadcrl::daemon {

namespace {

constexpr const char* kNames[] = {"debug", "info", "warning", "error"};
constexpr int kSyslogPriority[] = {7, 6, 4, 3};

// True when stderr is the journal stream systemd announced ("device:inode").
bool stderr_is_journal() {
  const char* stream = std::getenv("JOURNAL_STREAM");
  struct stat st {};
  if (!stream || ::fstat(2, &st) != 0) return false;
  return std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino) == stream;
}

}  // namespace

LogLevel parse_log_level(const std::string& name) {
  for (int k = 0; k < 4; ++k)
    if (name == kNames[k]) return static_cast<LogLevel>(k);
  throw std::invalid_argument("log level '" + name + "': expected debug, info, warning or error");
}

void Log::configure(LogLevel level, const std::string& file) {
  level_ = level;
  file_ = file;
  reopen();
}

void Log::reopen() {
  journal_ = file_.empty() && stderr_is_journal();
  if (file_.empty()) return;
  const int fd = ::open(file_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0640);
  if (fd < 0) throw std::system_error(errno, std::generic_category(), "open log file " + file_);
  if (fd_ > 2) ::close(fd_);
  fd_ = fd;
}

void Log::write(LogLevel level, const std::string& line) const {
  if (level < level_) return;
  const int k = static_cast<int>(level);
  char prefix[64];
  if (journal_) {
    std::snprintf(prefix, sizeof prefix, "<%d>", kSyslogPriority[k]);
  } else {
    const std::time_t now = std::time(nullptr);
    std::tm tm{};
    ::localtime_r(&now, &tm);
    const std::size_t n = std::strftime(prefix, sizeof prefix, "%Y-%m-%d %H:%M:%S", &tm);
    std::snprintf(prefix + n, sizeof prefix - n, " [%s] ", kNames[k]);
  }
  std::string out(prefix);
  out.append(line).push_back('\n');
  // One write per line, so lines from several processes do not interleave; a failed log
  // write has nowhere to be reported.
  [[maybe_unused]] const ssize_t n = ::write(fd_, out.data(), out.size());
}

}  // namespace quadcrl::daemon
