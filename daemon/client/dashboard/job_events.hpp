// One job's live events for the dashboard's page, as Server-Sent Events messages: quadcrld's
// `watch` stream relayed, after a "history" message that holds what the job logged before
// (metrics.csv and eval.csv rows, by `metrics` requests on a second connection), and with an
// "eval" message whenever eval.csv grew. The watch starts before the history is read, so no
// update falls between them; the page drops the ones it got twice (by `updates`).
//
// Not thread-safe: one per stream.
#pragma once

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "daemon/common/daemon_connection.hpp"

namespace quadcrl::daemon {

class JobEvents {
 public:
  // Sends `watch`; throws DaemonRefusal (not_found, ...) or std::runtime_error (no daemon).
  JobEvents(const std::string& socket, const std::string& job);

  // The next message: the history first, then one per daemon event; a comment (keep-alive)
  // when nothing came within `poll_ms`; empty once the job's end was sent.
  std::string next(int poll_ms);

 private:
  nlohmann::json rows_of(const std::string& file, int rows);  // a `metrics` reply
  std::string new_evaluations();                              // an "eval" message, or ""

  std::string socket_, job_;
  DaemonConnection watch_;
  std::string pending_;            // the history, until sent
  double last_eval_poll_s_ = 0.0;  // monotonic_s()
  double last_eval_updates_ = -1;  // the `updates` of the newest eval.csv row sent
  bool ended_ = false;
};

// "event: NAME\ndata: JSON\n\n"
std::string sse_message(const std::string& event, const nlohmann::json& data);

}  // namespace quadcrl::daemon
