// `quadcrl dashboard`'s HTTP server (Boost.Beast): the page and a small JSON API over
// quadcrld's control socket, spoken as the user who started it — the daemon's permission
// model is the socket's, unchanged. It listens on 127.0.0.1 only; RequestGuard refuses
// requests without the run's token or from another origin (403).
//
//   GET  /?token=T                          the page (its assets under /assets/NAME?token=T)
//   GET  /api/jobs?token=T                  quadcrld's `list`
//   GET  /api/jobs/JOB/events?token=T       Server-Sent Events: "history" (the watch's first
//                                           event, the last 5,000 rows of metrics.csv and
//                                           eval.csv), then "progress", "eval" and "end"
//                                           as the job goes
//   POST /api/jobs/JOB/cancel|checkpoint    quadcrld's `cancel` / `checkpoint`
//   POST /api/jobs/JOB/fly                  flies the job's best policy (job_flight.hpp)
//
// Bounds: request bodies (max_body_bytes; none is needed) and heads (8 KiB), open
// connections (max_connections: a new one takes the place of the one that has waited longest
// for its request), open event streams (max_streams; 503 beyond), one flight at a time (409
// while one runs). Every request — the wait for it on a kept-alive connection included — must
// arrive whole within request_deadline_s, however slowly it trickles in; a reply a client
// reads too slowly is given up after the same time. A daemon refusal keeps its meaning:
// not_found 404, invalid_state 409, forbidden 403, others 400; an unreachable daemon is 502.
//
// Thread-safety: each connection is served on a thread of its own (Boost.Beast, blocking
// reads and writes, ended by shutting its socket down at its deadline); run() accepts in one
// thread, stop() may be called from any other.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <mutex>
#include <string>

#include "daemon/client/dashboard/request_guard.hpp"
#include "daemon/client/dashboard/stream_slots.hpp"

namespace quadcrl::daemon {

struct DashboardConfig {
  std::string socket;   // quadcrld's control socket
  int port = 8080;      // 0: any free port
  int max_streams = 8;  // event streams open at once
  std::size_t max_body_bytes = 1024;
  int max_connections = 64;
  double request_deadline_s = 10.0;
};

class DashboardServer {
 public:
  // Binds 127.0.0.1:port; throws std::runtime_error naming the port when it cannot.
  explicit DashboardServer(DashboardConfig config, std::string token = random_token());
  ~DashboardServer();
  DashboardServer(const DashboardServer&) = delete;
  DashboardServer& operator=(const DashboardServer&) = delete;

  int port() const { return port_; }
  std::string url() const;  // http://127.0.0.1:PORT/?token=T
  void run();               // serves until stop()
  void stop();

 private:
  struct Listener;
  struct Connection;
  struct Reply;
  void serve(Connection& c);
  bool serve_request(Connection& c);
  Reply route(const std::string& method, const std::string& path);
  Reply serve_asset(const std::string& name) const;
  Reply fly(const std::string& job);
  void stream_events(Connection& c, const std::string& job, unsigned version);
  bool write_reply(Connection& c, Reply reply, unsigned version, bool keep_alive);
  bool write_all(Connection& c, const std::string& bytes);
  void linger_until_read(Connection& c);
  bool read_whole(Connection& c);
  void start_deadline(Connection& c, bool reading);
  void watch_deadlines();

  DashboardConfig config_;
  std::unique_ptr<Listener> listener_;
  int port_;
  RequestGuard guard_;
  StreamSlots streams_;
  std::atomic<bool> stopping_{false};
  std::mutex flight_;  // one flight at a time: it takes a core for a second or so
};

}  // namespace quadcrl::daemon
