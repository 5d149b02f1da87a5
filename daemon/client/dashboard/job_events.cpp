#include "daemon/client/dashboard/job_events.hpp"

#include <algorithm>

#include "core/clock.hpp"

namespace quadcrl::daemon {

namespace {

// What the page gets of the job's past: its last 5,000 updates (a `metrics` reply of them, at
// about 80 bytes a row, stays well within DaemonConnection's 1-MiB line).
constexpr int kHistoryRows = 5'000;
constexpr int kEvalRowsPerPoll = 20;
constexpr double kEvalPollInterval_s = 1.0;
// The update count of a row of a `metrics` reply, found by the column's name.
double updates_of(const nlohmann::json& reply, const nlohmann::json& row) {
  const nlohmann::json& columns = reply.at("columns");
  const auto column = std::find(columns.begin(), columns.end(), "updates");
  const auto index = static_cast<std::size_t>(column - columns.begin());
  return column != columns.end() && index < row.size() ? row.at(index).get<double>() : 0.0;
}

}  // namespace

std::string sse_message(const std::string& event, const nlohmann::json& data) {
  return "event: " + event + "\ndata: " + data.dump() + "\n\n";  // dump() has no newline
}

JobEvents::JobEvents(const std::string& socket, const std::string& job) : socket_(socket), job_(job), watch_(socket) {
  const nlohmann::json first = watch_.request({{"cmd", "watch"}, {"job", job}});
  nlohmann::json evaluations = rows_of("eval", kHistoryRows);
  if (!evaluations["rows"].empty()) last_eval_updates_ = updates_of(evaluations, evaluations["rows"].back());
  pending_ = sse_message("history", {{"watching", first}, {"metrics", rows_of("metrics", kHistoryRows)}, {"evals", evaluations}});
  last_eval_poll_s_ = monotonic_s();
}

nlohmann::json JobEvents::rows_of(const std::string& file, int rows) {
  return DaemonConnection(socket_).request({{"cmd", "metrics"}, {"job", job_}, {"rows", rows}, {"file", file}});
}

std::string JobEvents::new_evaluations() {
  last_eval_poll_s_ = monotonic_s();
  nlohmann::json reply = rows_of("eval", kEvalRowsPerPoll);
  nlohmann::json fresh = nlohmann::json::array();
  for (const nlohmann::json& row : reply["rows"])
    if (updates_of(reply, row) > last_eval_updates_) fresh.push_back(row);
  if (fresh.empty()) return "";
  last_eval_updates_ = updates_of(reply, fresh.back());
  reply["rows"] = fresh;
  return sse_message("eval", reply);
}

std::string JobEvents::next(int poll_ms) {
  if (!pending_.empty()) return std::exchange(pending_, "");
  if (ended_) return "";
  if (!watch_.readable_within(poll_ms)) return ": waiting\n\n";
  const nlohmann::json event = watch_.next();
  const std::string name = event.value("event", "progress");
  ended_ = name == "end" || name == "interrupted";
  // The job's last evaluation may land just before its end: look then whatever the interval.
  const bool look = ended_ || monotonic_s() - last_eval_poll_s_ >= kEvalPollInterval_s;
  const std::string evaluations = look ? new_evaluations() : "";
  const std::string message = sse_message(name, event);
  return ended_ ? evaluations + message : message + evaluations;
}

}  // namespace quadcrl::daemon
