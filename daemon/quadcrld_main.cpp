// quadcrld — the parameter daemon: owns training jobs, their shared-memory segments and
// workers; takes requests on a Unix control socket (docs/protocol.md). Runs in the
// foreground, logging one line per event to stderr, or under systemd (Type=notify, socket
// activation; daemon/systemd/).
//
// Exit codes: 0 after SIGTERM, SIGINT or a shutdown request (running jobs checkpointed and
// stopped, to resume at the next start); 1 a runtime failure; 2 bad options or configuration.
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include <CLI/CLI.hpp>

#include "daemon/server.hpp"

namespace {

using quadcrl::daemon::DaemonConfig;

std::string default_state_dir() {
  if (const char* d = std::getenv("STATE_DIRECTORY"); d && *d) return d;
  if (::geteuid() == 0) return "/var/lib/quadcrld";
  if (const char* x = std::getenv("XDG_STATE_HOME"); x && *x) return std::string(x) + "/quadcrld";
  if (const char* h = std::getenv("HOME"); h && *h) return std::string(h) + "/.local/state/quadcrld";
  return "";
}

void add_options(CLI::App& app, DaemonConfig& c) {
  app.set_config("--config", "", "Read these options from a file (INI or TOML: key = value, e.g. max-jobs = 2)");
  app.add_option("--socket", c.socket_path, "Control socket (created 0660; ignored when systemd passes one)")->capture_default_str();
  app.add_option("--state-dir", c.state_dir, "Job table and job folders")->capture_default_str();
  app.add_option("--max-jobs", c.max_jobs, "Jobs running at once")->capture_default_str()->check(CLI::Range(1, 1024));
  app.add_option("--max-workers", c.max_workers, "Worker processes over all running jobs (0: the core count)")
      ->capture_default_str()->check(CLI::Range(0, 4096));
  app.add_option("--checkpoint-seconds", c.checkpoint_seconds,
                 "Ask every running job for a checkpoint this often, besides its own checkpoint_every (0: never)")
      ->capture_default_str()->check(CLI::Range(0.0, 1e6));
  app.add_option("--log-level", c.log_level, "debug | info | warning | error")->capture_default_str()
      ->check(CLI::IsMember({"debug", "info", "warning", "error"}));
  app.add_option("--log-file", c.log_file, "Log here instead of stderr (SIGHUP reopens it)");
  app.add_option("--group", c.group, "Members of this group (as their primary group) may connect too");
  app.add_option("--max-clients", c.max_clients, "Connected clients at once")->capture_default_str()->check(CLI::Range(1, 10000));
  app.add_option("--idle-timeout", c.idle_timeout_s, "Close a client idle this long (s)")->capture_default_str()
      ->check(CLI::Range(1.0, 1e6));
}

DaemonConfig parse(int argc, char** argv) {
  DaemonConfig c;
  c.socket_path = quadcrl::daemon::default_socket_path();
  c.state_dir = default_state_dir();
  CLI::App app{"quadcrld — the quadcrl parameter daemon. Signals: SIGTERM/SIGINT stop (jobs checkpoint and resume at the "
               "next start), SIGHUP reopens the log and reloads --config."};
  add_options(app, c);
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help
    std::exit(app.exit(e));
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(e.what());
  }
  return c;
}

// The socket systemd passed (quadcrld.socket), or -1.
int socket_from_systemd() {
  const int n = sd_listen_fds(1);
  if (n <= 0) return -1;
  if (n > 1) throw std::runtime_error("systemd passed " + std::to_string(n) + " sockets; expected one");
  if (sd_is_socket_unix(SD_LISTEN_FDS_START, SOCK_STREAM, 1, nullptr, 0) <= 0)
    throw std::runtime_error("the socket systemd passed is not a listening Unix stream socket");
  return SD_LISTEN_FDS_START;
}

}  // namespace

int main(int argc, char** argv) {
  quadcrl::daemon::Log log;
  try {
    const DaemonConfig config = parse(argc, argv);
    log.configure(quadcrl::daemon::parse_log_level(config.log_level), config.log_file);
    const auto reload = [&] {
      DaemonConfig c = parse(argc, argv);
      log.configure(quadcrl::daemon::parse_log_level(c.log_level), c.log_file);
      return c;
    };
    quadcrl::daemon::Server server(config, log, socket_from_systemd(), reload);
    server.run();
    return 0;
  } catch (const std::invalid_argument& e) {
    log.error(std::string("quadcrld: ") + e.what());
    return 2;
  } catch (const std::exception& e) {
    log.error(std::string("quadcrld: ") + e.what());
    sd_notifyf(0, "STATUS=failed: %s", e.what());
    return 1;
  }
}
