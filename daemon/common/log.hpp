// quadcrld's log: one line per event on stderr, with its level — as "<N>" syslog prefixes
// when stderr is the journal (systemd sets JOURNAL_STREAM), as "[level]" otherwise — or on a
// log file that SIGHUP reopens.
#pragma once

#include <string>

namespace quadcrl::daemon {

enum class LogLevel { kDebug, kInfo, kWarning, kError };

LogLevel parse_log_level(const std::string& name);  // debug | info | warning | error

class Log {
 public:
  // `file`: empty for stderr.
  void configure(LogLevel level, const std::string& file);
  void reopen();  // after logrotate moved the file (SIGHUP)
  void write(LogLevel level, const std::string& line) const;
  void debug(const std::string& line) const { write(LogLevel::kDebug, line); }
  void info(const std::string& line) const { write(LogLevel::kInfo, line); }
  void warning(const std::string& line) const { write(LogLevel::kWarning, line); }
  void error(const std::string& line) const { write(LogLevel::kError, line); }

 private:
  LogLevel level_ = LogLevel::kInfo;
  std::string file_;
  int fd_ = 2;
  bool journal_ = false;
};

}  // namespace quadcrl::daemon
