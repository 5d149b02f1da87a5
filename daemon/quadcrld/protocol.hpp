// quadcrld's requests (docs/protocol.md), on the JSON-lines conventions both daemons share
// (daemon/common/json_lines.hpp). Parsing is strict — types, ranges, job ids, unknown
// fields — and never trusts a size.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "daemon/common/json_lines.hpp"
#include "workers/jobs/job_spec.hpp"

namespace quadcrl::daemon {

inline constexpr std::size_t kMaxLineBytes = 64 * 1024;  // a request or reply line, newline excluded

enum class Command { kSubmit, kStatus, kList, kCancel, kForget, kWatch, kMetrics, kCheckpoint, kShutdown };

struct Request {
  Command command = Command::kList;
  std::string job;               // status (optional), cancel, forget, watch, metrics, checkpoint
  workers::JobSpec spec;         // submit
  int rows = 20;                 // metrics: the last N rows
  std::string file = "metrics";  // metrics: of metrics.csv, or of eval.csv ("eval")
};

// Throws ProtocolError: line_too_long, bad_json, bad_request, unsupported_version,
// unknown_command, bad_field.
Request parse_request(std::string_view line);

bool is_job_id(std::string_view id);  // "job-" and 1–32 characters of [a-z0-9-]

}  // namespace quadcrl::daemon
