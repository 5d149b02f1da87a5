// The control protocol of quadcrld (docs/protocol.md): newline-delimited JSON over a Unix
// stream socket, version 1. A request is one object {"v": 1, "cmd": ..., ...}; every reply
// is {"ok": true, ...} or {"ok": false, "error": {"code": ..., "message": ...}}. Parsing is
// strict — types, ranges, job ids, unknown fields — and never trusts a size.
#pragma once

#include <cstddef>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "daemon/job_spec.hpp"

namespace quadcrl::daemon {

inline constexpr int kProtocolVersion = 1;
inline constexpr std::size_t kMaxLineBytes = 64 * 1024;  // a request or reply line, newline excluded

// A request the daemon refuses; `code` is one of the codes of docs/protocol.md.
struct ProtocolError : std::runtime_error {
  ProtocolError(std::string code, const std::string& message) : std::runtime_error(message), code(std::move(code)) {}
  std::string code;
};

enum class Command { kSubmit, kStatus, kList, kCancel, kWatch, kMetrics, kCheckpoint, kShutdown };

struct Request {
  Command command = Command::kList;
  std::string job;  // status (optional), cancel, watch, metrics, checkpoint
  JobSpec spec;     // submit
  int rows = 20;    // metrics: the last N rows
};

// Throws ProtocolError: bad_json, bad_request, unsupported_version, unknown_command, bad_field.
Request parse_request(std::string_view line);
// What every request of quadcrld and soiamd is: a line of at most `max_bytes` holding a JSON
// object with "v": 1. Throws ProtocolError: line_too_long, bad_json, bad_request,
// unsupported_version.
nlohmann::json parse_request_object(std::string_view line, std::size_t max_bytes);

bool is_job_id(std::string_view id);

// Where client and daemon meet by default: $QUADCRL_SOCKET, else $RUNTIME_DIRECTORY/quadcrld.sock
// (systemd), else /run/quadcrld/quadcrld.sock for root and $XDG_RUNTIME_DIR/quadcrld.sock
// (or /tmp/quadcrld-<uid>.sock) for anyone else.
std::string default_socket_path();  // "job-" and 1–32 characters of [a-z0-9-]
// The same for soiamd: $SOIAMD_SOCKET, else $RUNTIME_DIRECTORY/soiamd.sock, else
// /run/soiamd/soiamd.sock for root and $XDG_RUNTIME_DIR/soiamd.sock (or
// /tmp/soiamd-<uid>.sock) for anyone else.
std::string default_soiam_socket_path();
// A daemon's state directory: $STATE_DIRECTORY (systemd), else /var/lib/<daemon> for root,
// $XDG_STATE_HOME/<daemon> or ~/.local/state/<daemon> for anyone else; empty without HOME.
std::string default_state_dir(const std::string& daemon);

// One reply line each, newline included.
std::string ok_line(nlohmann::json body = nlohmann::json::object());
std::string error_line(const std::string& code, const std::string& message);

}  // namespace quadcrl::daemon
