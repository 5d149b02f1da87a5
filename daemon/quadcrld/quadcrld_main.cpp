// quadcrld — the parameter daemon: owns training jobs, their shared-memory segments and
// workers; takes requests on a Unix control socket (docs/protocol.md). Runs in the
// foreground, logging one line per event to stderr, or under systemd (Type=notify, socket
// activation; daemon/systemd/).
//
// Exit codes: 0 after SIGTERM, SIGINT or a shutdown request (running jobs checkpointed and
// stopped, to resume at the next start); 1 a runtime failure, or a job table that could not be
// saved at the end (the job records hold an older state); 2 bad options or configuration.

#include <CLI/CLI.hpp>

#include "daemon/common/daemon_runtime.hpp"
#include "daemon/common/version.hpp"
#include "daemon/quadcrld/server.hpp"

namespace {

using quadcrl::daemon::DaemonConfig;

void add_options(CLI::App& app, DaemonConfig& c) {
  app.set_version_flag("--version", quadcrl::daemon::version_line("quadcrld"));
  app.set_config("--config", "", "Read these options from a file (INI or TOML: key = value, e.g. max-jobs = 2)");
  app.allow_config_extras(CLI::config_extras_mode::error);  // a misspelt option is named, not ignored
  app.add_option("--socket", c.socket_path, "Control socket (created 0660; ignored when systemd passes one)")
      ->capture_default_str();
  app.add_option("--state-dir", c.state_dir, "Job table and job folders")->capture_default_str();
  app.add_option("--max-jobs", c.max_jobs, "Jobs running at once")->capture_default_str()->check(CLI::Range(1, 1024));
  app.add_option("--max-workers", c.max_workers, "Worker processes over all running jobs (0: the core count)")
      ->capture_default_str()
      ->check(CLI::Range(0, 4096));
  app.add_option("--checkpoint-seconds", c.checkpoint_seconds,
                 "Ask every running job for a checkpoint this often, besides its own checkpoint_every (0: never)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--log-level", c.log_level, "debug | info | warning | error")
      ->capture_default_str()
      ->check(CLI::IsMember({"debug", "info", "warning", "error"}));
  app.add_option("--log-file", c.log_file, "Log here instead of stderr (SIGHUP reopens it)");
  app.add_option("--group", c.group, "Members of this group (as their primary group or another) may connect too");
  app.add_option("--admin-group", c.admin_group,
                 "Members of this group (primary or supplementary) may also shut the daemon down and cancel anyone's jobs");
  app.add_option("--plugin-dir", c.plugin_dir,
                 "A daemon that is not root runs plugin tasks of other users only from libraries in this folder "
                 "(owned by root or the daemon's user, writable by no one else)");
  app.add_option("--mpirun", c.mpirun, "Runs the jobs whose spec names hosts (a path, or a name looked up in PATH)")
      ->capture_default_str();
  app.add_option("--mpirun-options", c.mpirun_options,
                 "mpirun's options before the job's own, separated by spaces (e.g. --mca btl self,tcp --oversubscribe)");
  app.add_option("--quadcrl-program", c.quadcrl_program,
                 "The rank program of a job on several hosts, at this path on every host (default: the quadcrl beside quadcrld)");
  quadcrl::daemon::add_client_limit_options(app, c.clients);
}

DaemonConfig parse(int argc, char** argv) {
  DaemonConfig c;
  c.socket_path = quadcrl::daemon::default_quadcrld_socket();
  c.state_dir = quadcrl::daemon::default_state_dir("quadcrld");
  CLI::App app{
      "quadcrld — the quadcrl parameter daemon. Signals: SIGTERM/SIGINT stop (jobs checkpoint and resume at the "
      "next start), SIGHUP reopens the log and reloads --config."};
  add_options(app, c);
  quadcrl::daemon::parse_daemon_command_line(app, argc, argv);
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  quadcrl::daemon::Log log;
  return quadcrl::daemon::run_daemon("quadcrld", log, [&] {
    const DaemonConfig config = parse(argc, argv);
    log.configure(quadcrl::daemon::parse_log_level(config.log_level), config.log_file);
    const auto reload = [&] {
      DaemonConfig c = parse(argc, argv);
      log.configure(quadcrl::daemon::parse_log_level(c.log_level), c.log_file);
      return c;
    };
    quadcrl::daemon::Server server(config, log, quadcrl::daemon::socket_from_systemd(), reload);
    return server.run() ? 0 : 1;
  });
}
