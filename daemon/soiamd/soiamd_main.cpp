// soiamd — the SOIAM memory service: one data pool of associative memories (coarse and fine,
// per axis) that clients teach with demonstrations and ask for commands, over a Unix
// socket (docs/protocol.md, "soiamd"). Runs in the foreground, logging one line per event to
// stderr, or under systemd (Type=notify, socket activation; daemon/systemd/).
//
// Exit codes: 0 after SIGTERM, SIGINT or a shutdown request, the memory saved; 1 a runtime
// failure — a damaged memory file at start (left untouched), or a last save that failed;
// 2 bad options.
#include <string>

#include <CLI/CLI.hpp>

#include "daemon/common/daemon_runtime.hpp"
#include "daemon/common/json_lines.hpp"
#include "daemon/common/version.hpp"
#include "daemon/soiamd/soiam_server.hpp"

namespace {

using quadcrl::daemon::SoiamConfig;

void add_options(CLI::App& app, SoiamConfig& c) {
  app.set_version_flag("--version", quadcrl::daemon::version_line("soiamd"));
  app.set_config("--config", "", "Read these options from a file (INI or TOML: key = value, e.g. save-every = 30)");
  app.allow_config_extras(CLI::config_extras_mode::error);  // a misspelt option is named, not ignored
  app.add_option("--socket", c.socket_path, "Socket (created 0660; ignored when systemd passes one)")->capture_default_str();
  app.add_option("--memory", c.memory_path, "Memory file: loaded at start if it exists, saved atomically")->capture_default_str();
  app.add_option("--save-every", c.save_every_s, "Save this often when something changed (s; 0: on request and at exit only)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e6));
  app.add_option("--mode", c.mode, "learn | recall | both")
      ->capture_default_str()
      ->check(CLI::IsMember({"learn", "recall", "both"}));
  quadcrl::daemon::add_pool_options(app, c.pool);
  app.add_option("--age-max", c.soinn.age_max, "SOINN: edges older than this are removed (of a new memory)")
      ->capture_default_str();
  app.add_option("--lambda", c.soinn.lambda, "SOINN: sparse nodes are deleted every this many inputs")->capture_default_str();
  app.add_option("--eta", c.soinn.eta, "SOINN: nodes with fewer neighbours than this are the sparse ones")->capture_default_str();
  app.add_option("--group", c.group, "Members of this group (as their primary group or another) may connect too");
  app.add_option("--admin-group", c.admin_group, "Members of this group (primary or supplementary) may also shut soiamd down");
  quadcrl::daemon::add_client_limit_options(app, c.clients);
  app.add_option("--log-level", c.log_level, "debug | info | warning | error")
      ->capture_default_str()
      ->check(CLI::IsMember({"debug", "info", "warning", "error"}));
}

SoiamConfig parse(int argc, char** argv) {
  SoiamConfig c;
  c.socket_path = quadcrl::daemon::default_soiamd_socket();
  if (const std::string state = quadcrl::daemon::default_state_dir("soiamd"); !state.empty())
    c.memory_path = state + "/memory.soim";
  CLI::App app{"soiamd — the SOIAM memory service. Signals: SIGTERM/SIGINT save the memory and stop."};
  add_options(app, c);
  quadcrl::daemon::parse_daemon_command_line(app, argc, argv);
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  quadcrl::daemon::Log log;
  return quadcrl::daemon::run_daemon("soiamd", log, [&] {
    const SoiamConfig config = parse(argc, argv);
    log.configure(quadcrl::daemon::parse_log_level(config.log_level), "");
    quadcrl::daemon::SoiamServer server(config, log, quadcrl::daemon::socket_from_systemd());
    return server.run() ? 0 : 1;
  });
}
