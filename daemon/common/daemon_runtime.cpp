#include "daemon/common/daemon_runtime.hpp"

#include <signal.h>
#include <sys/signalfd.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdlib>
#include <stdexcept>
#include <system_error>

#include "daemon/common/service_manager.hpp"

namespace quadcrl::daemon {

void add_client_limit_options(CLI::App& app, ClientLimits& limits) {
  app.add_option("--max-clients", limits.max_clients, "Connected clients at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--max-clients-per-uid", limits.max_clients_per_uid,
                 "Connected clients of one user at once (root and the daemon's own user too)")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  app.add_option("--idle-timeout", limits.idle_timeout_s, "Close a client idle this long (s)")
      ->capture_default_str()
      ->check(CLI::Range(1.0, 1e6));
  app.add_option("--line-deadline", limits.line_deadline_s,
                 "Close a client that takes longer than this to send one request line, from its first byte (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.1, 1e6));
}

void parse_daemon_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help, --version
    std::exit(app.exit(e));
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(e.what());
  }
}

int run_daemon(const std::string& daemon, const Log& log, const std::function<int()>& body) {
  ::umask(027);  // what the daemon writes is its own and its group's: folders 0750, files 0640
  try {
    return body();
  } catch (const std::invalid_argument& e) {
    log.error(daemon + ": " + e.what());
    return 2;
  } catch (const std::exception& e) {
    log.error(daemon + ": " + e.what());
    notify_service_manager(std::string("STATUS=failed: ") + e.what());
    return 1;
  }
}

int create_signal_fd(std::initializer_list<int> signals, std::initializer_list<int> also_blocked) {
  sigset_t set;
  sigemptyset(&set);
  for (int s : signals) sigaddset(&set, s);
  sigset_t blocked = set;
  for (int s : also_blocked) sigaddset(&blocked, s);
  if (sigprocmask(SIG_BLOCK, &blocked, nullptr) != 0) throw std::system_error(errno, std::generic_category(), "sigprocmask");
  const int fd = ::signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
  if (fd < 0) throw std::system_error(errno, std::generic_category(), "signalfd");
  return fd;
}

}  // namespace quadcrl::daemon
