#include "daemon/client/dashboard/dashboard_server.hpp"

#include <httplib.h>

#include <stdexcept>

#include "daemon/client/dashboard/dashboard_assets.hpp"
#include "daemon/client/dashboard/job_events.hpp"
#include "daemon/client/dashboard/job_flight.hpp"
#include "daemon/common/daemon_connection.hpp"

namespace quadcrl::daemon {

namespace {

constexpr const char* kJobPattern = "/api/jobs/(job-[a-z0-9-]{1,32})";
constexpr int kStreamPollMs = 1000;  // how often a quiet stream looks whether to stop
constexpr const char* kJson = "application/json";
constexpr std::string_view kTokenPlaceholder = "__TOKEN__";  // in index.html's asset URLs

// httplib's default socket options add SO_REUSEPORT, with which a second dashboard of the same
// user would share the port (and the first one's connections) instead of failing to bind.
void reuse_address_only(socket_t socket) {
  const int yes = 1;
  ::setsockopt(socket, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
}

int bind_loopback(httplib::Server& http, int port) {
  http.set_socket_options(reuse_address_only);
  const int bound = port == 0 ? http.bind_to_any_port("127.0.0.1") : (http.bind_to_port("127.0.0.1", port) ? port : -1);
  if (bound <= 0)
    throw std::runtime_error("cannot listen on 127.0.0.1:" + std::to_string(port) + " (in use? --port names another)");
  return bound;
}

// Headers for every answer: nothing cached (the token is in the URLs), no framing by other
// pages, scripts and styles from this origin only, no Referer carrying the token elsewhere.
httplib::Headers safety_headers() {
  return {{"Cache-Control", "no-store"},
          {"X-Frame-Options", "DENY"},
          {"X-Content-Type-Options", "nosniff"},
          {"Referrer-Policy", "no-referrer"},
          {"Content-Security-Policy", "default-src 'self'; style-src 'self' 'unsafe-inline'; frame-ancestors 'none'"}};
}

void reply_json(httplib::Response& res, const nlohmann::json& body, int status = 200) {
  res.status = status;
  res.set_content(body.dump(), kJson);
}

int status_of_refusal(const std::string& code) {
  if (code == "not_found") return 404;
  if (code == "invalid_state" || code == "busy") return 409;
  if (code == "forbidden") return 403;
  return 400;
}

// What a handler threw, as the page is told it: {"error": message}.
void reply_error(httplib::Response& res, std::exception_ptr thrown) {
  try {
    std::rethrow_exception(thrown);
  } catch (const DaemonRefusal& e) {
    reply_json(res, {{"error", e.what()}, {"code", e.code}}, status_of_refusal(e.code));
  } catch (const std::invalid_argument& e) {
    reply_json(res, {{"error", e.what()}}, 400);
  } catch (const std::exception& e) {
    reply_json(res, {{"error", e.what()}}, 502);
  }
}

RequestFacts facts_of(const httplib::Request& req) {
  return {req.method, req.get_param_value("token"), req.get_header_value("Host"), req.get_header_value("Origin"),
          req.get_header_value("Sec-Fetch-Site")};
}

}  // namespace

DashboardServer::DashboardServer(DashboardConfig config, std::string token)
    : config_(std::move(config)),
      http_(std::make_unique<httplib::Server>()),
      port_(bind_loopback(*http_, config_.port)),
      guard_(std::move(token), port_),
      streams_(config_.max_streams) {
  const int threads = config_.max_streams + 4;  // streams hold theirs; the rest serve the page
  http_->new_task_queue = [threads] { return new httplib::ThreadPool(static_cast<std::size_t>(threads)); };
  http_->set_payload_max_length(config_.max_body_bytes);
  http_->set_default_headers(safety_headers());
  http_->set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr e) { reply_error(res, e); });
  http_->set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    const Verdict verdict = guard_.check(facts_of(req));
    if (verdict.allowed()) return httplib::Server::HandlerResponse::Unhandled;
    reply_json(res, {{"error", verdict.reason}}, verdict.status);
    return httplib::Server::HandlerResponse::Handled;
  });
  add_routes();
}

DashboardServer::~DashboardServer() = default;

std::string DashboardServer::url() const { return guard_.origin() + "/?token=" + guard_.token(); }

void DashboardServer::run() {
  if (!http_->listen_after_bind() && !stopping_) throw std::runtime_error("the dashboard's server stopped on an error");
}

void DashboardServer::stop() {
  stopping_ = true;
  http_->stop();
}

void DashboardServer::add_routes() {
  http_->Get("/", [this](const httplib::Request&, httplib::Response& res) { serve_asset("index.html", res); });
  http_->Get("/assets/([A-Za-z0-9.]+)",
             [this](const httplib::Request& req, httplib::Response& res) { serve_asset(req.matches[1], res); });
  http_->Get("/api/jobs", [this](const httplib::Request&, httplib::Response& res) {
    reply_json(res, DaemonConnection(config_.socket).request({{"cmd", "list"}}));
  });
  http_->Get(std::string(kJobPattern) + "/events",
             [this](const httplib::Request& req, httplib::Response& res) { stream_events(req.matches[1], res); });
  http_->Post(std::string(kJobPattern) + "/(cancel|checkpoint)", [this](const httplib::Request& req, httplib::Response& res) {
    reply_json(res, DaemonConnection(config_.socket).request({{"cmd", req.matches[2].str()}, {"job", req.matches[1].str()}}));
  });
  http_->Post(std::string(kJobPattern) + "/fly",
              [this](const httplib::Request& req, httplib::Response& res) { fly(req.matches[1], res); });
}

// index.html names its assets with kTokenPlaceholder in their query: the page it becomes
// carries this run's token in every URL it loads.
void DashboardServer::serve_asset(const std::string& name, httplib::Response& res) const {
  for (const DashboardAsset& a : dashboard_assets()) {
    if (a.name != name) continue;
    std::string body(a.body);
    if (name == "index.html")
      for (std::size_t at; (at = body.find(kTokenPlaceholder)) != std::string::npos;)
        body.replace(at, kTokenPlaceholder.size(), guard_.token());
    res.set_content(body, std::string(a.content_type));
    return;
  }
  reply_json(res, {{"error", "no asset " + name}}, 404);
}

void DashboardServer::stream_events(const std::string& job, httplib::Response& res) {
  std::shared_ptr<void> slot = streams_.try_take();
  if (!slot)
    return reply_json(res, {{"error", "too many event streams open (at most " + std::to_string(config_.max_streams) + ")"}}, 503);
  auto events = std::make_shared<JobEvents>(config_.socket, job);  // a refusal (not_found) is the answer
  res.set_chunked_content_provider("text/event-stream", [this, events, slot](std::size_t, httplib::DataSink& sink) {
    if (stopping_) return false;
    std::string message;
    try {
      message = events->next(kStreamPollMs);
    } catch (const std::exception& e) {  // the daemon went away: the page is told, then the stream ends
      message = sse_message("failure", {{"error", e.what()}});
      sink.write(message.data(), message.size());
      sink.done();
      return true;
    }
    if (message.empty()) {
      sink.done();
      return true;
    }
    return sink.write(message.data(), message.size());
  });
}

void DashboardServer::fly(const std::string& job, httplib::Response& res) {
  std::unique_lock lock(flight_, std::try_to_lock);
  if (!lock) return reply_json(res, {{"error", "a flight is already running"}}, 409);
  const nlohmann::json record = DaemonConnection(config_.socket).request({{"cmd", "status"}, {"job", job}})["job"];
  reply_json(res, fly_best_policy(record, 1));
}

}  // namespace quadcrl::daemon
