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

bool is_job_id(std::string_view id);

// Where client and daemon meet by default: $QUADCRL_SOCKET, else $RUNTIME_DIRECTORY/quadcrld.sock
// (systemd), else /run/quadcrld/quadcrld.sock for root and $XDG_RUNTIME_DIR/quadcrld.sock
// (or /tmp/quadcrld-<uid>.sock) for anyone else.
std::string default_socket_path();  // "job-" and 1–32 characters of [a-z0-9-]

// One reply line each, newline included.
std::string ok_line(nlohmann::json body = nlohmann::json::object());
std::string error_line(const std::string& code, const std::string& message);

}  // namespace quadcrl::daemon
