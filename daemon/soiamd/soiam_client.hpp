// The client side of soiamd (docs/protocol.md, "soiamd"): SoiamClient, one connection that
// recalls and learns, and the `quadcrl soiam stats | save | load | reset | mode | shutdown`
// commands. Every command takes --socket and --json (the daemon's replies as JSON lines).
//
// Exit codes as for the other client commands (daemon/client/client_commands.hpp): 0 success; 1 the
// daemon cannot be reached; 2 bad options, or a request the daemon refused (its message on
// stderr).
#pragma once

#include <span>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "daemon/common/daemon_connection.hpp"
#include "daemon/soiamd/soiam_protocol.hpp"
#include "policy/soiam/data_pool.hpp"

namespace quadcrl::daemon {

// One connection to soiamd. Not thread-safe; a connection per thread.
class SoiamClient {
 public:
  // Throws std::runtime_error naming the socket when soiamd does not answer there.
  explicit SoiamClient(const std::string& socket_path);

  // The command for a window; false while soiamd's memory is empty. Throws DaemonRefusal
  // (e.g. wrong_mode) or std::runtime_error (the connection broke).
  bool recall(const policy::soiam::Window& window, policy::soiam::Recalled& out);
  // Learns successive samples of one flight (kWindow to kMaxLearnSamples of them).
  // teacher_delay_steps ≥ 0: the teacher's delay as estimated (soiamd's pool keeps it).
  policy::soiam::DemonstrationLearned learn(std::span<const policy::soiam::Sample> samples, policy::soiam::Planes planes,
                                            int teacher_delay_steps = -1);
  // Any request ("v" is added); throws DaemonRefusal.
  nlohmann::json request(nlohmann::json request);

 private:
  DaemonConnection connection_;
  std::string line_;  // the recall request, reused
};

// Adds the `soiam` command group with stats, save, load, reset, mode and shutdown; returns it
// (for commands added elsewhere, such as learn).
CLI::App& add_soiam_commands(CLI::App& app);

}  // namespace quadcrl::daemon
