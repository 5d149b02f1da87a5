#include "daemon/client/dashboard/dashboard_server.hpp"

#include <sys/socket.h>

#include <array>
#include <chrono>
#include <condition_variable>
#include <list>
#include <optional>
#include <regex>
#include <stdexcept>
#include <thread>
#include <utility>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http.hpp>

#include "daemon/client/dashboard/dashboard_assets.hpp"
#include "daemon/client/dashboard/job_events.hpp"
#include "daemon/client/dashboard/job_flight.hpp"
#include "daemon/common/daemon_connection.hpp"

namespace quadcrl::daemon {

namespace {

namespace asio = boost::asio;
namespace http = boost::beast::http;
using tcp = asio::ip::tcp;
using Clock = std::chrono::steady_clock;

const std::regex kJobPath("/api/jobs/(job-[a-z0-9-]{1,32})/(events|cancel|checkpoint|fly)");
const std::regex kAssetPath("/assets/([A-Za-z0-9.]+)");
constexpr int kStreamPollMs = 1000;  // how often a quiet stream looks whether to stop
constexpr std::size_t kMaxHeadBytes = 8 * 1024;
constexpr const char* kJson = "application/json";
constexpr std::string_view kTokenPlaceholder = "__TOKEN__";  // in index.html's asset URLs

// Headers for every answer: nothing cached (the token is in the URLs), no framing by other
// pages, scripts and styles from this origin only, no Referer carrying the token elsewhere.
constexpr std::array<std::pair<const char*, const char*>, 5> kSafetyHeaders{{
    {"Cache-Control", "no-store"},
    {"X-Frame-Options", "DENY"},
    {"X-Content-Type-Options", "nosniff"},
    {"Referrer-Policy", "no-referrer"},
    {"Content-Security-Policy", "default-src 'self'; style-src 'self' 'unsafe-inline'; frame-ancestors 'none'"},
}};

template <class Message>
void add_safety_headers(Message& m) {
  for (const auto& [name, value] : kSafetyHeaders) m.set(name, value);
}

int status_of_refusal(const std::string& code) {
  if (code == "not_found") return 404;
  if (code == "invalid_state" || code == "busy") return 409;
  if (code == "forbidden") return 403;
  return 400;
}

// A query parameter's value (the token: hex digits, nothing to decode); empty when absent.
std::string query_value(std::string_view query, std::string_view name) {
  while (!query.empty()) {
    const std::string_view pair = query.substr(0, query.find('&'));
    if (pair.size() > name.size() && pair.starts_with(name) && pair[name.size()] == '=')
      return std::string(pair.substr(name.size() + 1));
    query.remove_prefix(std::min(query.size(), pair.size() + 1));
  }
  return "";
}

// 127.0.0.1:port without SO_REUSEPORT, with which a second dashboard of the same user would
// share the port (and the first one's connections) instead of failing to bind.
int bind_loopback(tcp::acceptor& acceptor, int port) {
  boost::system::error_code error;
  const tcp::endpoint at(asio::ip::make_address_v4("127.0.0.1"), static_cast<unsigned short>(port));
  acceptor.open(at.protocol(), error);
  if (!error) acceptor.set_option(tcp::acceptor::reuse_address(true), error);
  if (!error) acceptor.bind(at, error);
  if (!error) acceptor.listen(asio::socket_base::max_listen_connections, error);
  if (error)
    throw std::runtime_error("cannot listen on 127.0.0.1:" + std::to_string(port) + " (" + error.message() +
                             "; in use? --port names another)");
  return acceptor.local_endpoint().port();
}

}  // namespace

struct DashboardServer::Reply {
  int status = 200;
  std::string content_type = kJson;
  std::string body;

  static Reply json(const nlohmann::json& body, int status = 200) {
    return {status, kJson, body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)};
  }
  // What a handler threw, as the page is told it: {"error": message}.
  static Reply error(std::exception_ptr thrown) {
    try {
      std::rethrow_exception(thrown);
    } catch (const DaemonRefusal& e) {
      return json({{"error", e.what()}, {"code", e.code}}, status_of_refusal(e.code));
    } catch (const std::invalid_argument& e) {
      return json({{"error", e.what()}}, 400);
    } catch (const std::exception& e) {
      return json({{"error", e.what()}}, 502);
    }
  }
};

// One client's connection, served on a thread of its own. Its deadline (guarded by the
// listener's mutex) runs while it waits for or reads a request and while a reply is written;
// the watcher shuts the socket down when it passes, which ends the blocked read or write.
struct DashboardServer::Connection {
  explicit Connection(tcp::socket s) : socket(std::move(s)) {}
  tcp::socket socket;
  boost::beast::flat_buffer buffer;  // what was read past the last request
  std::optional<Clock::time_point> deadline;
  bool reading = false;       // waiting for a request: the first to give way to a new client
  bool shut = false;          // its socket was shut down (its deadline, or another's place)
  Clock::time_point since{};  // when it began waiting
};

struct DashboardServer::Listener {
  asio::io_context io;
  tcp::acceptor acceptor{io};
  std::mutex mutex;
  std::condition_variable changed;
  std::list<Connection*> open;  // guarded by mutex
  int threads = 0;              // guarded by mutex: connection threads not yet ended

  void shut(Connection& c) {  // with mutex held
    ::shutdown(c.socket.native_handle(), SHUT_RDWR);
    c.deadline.reset();
    c.reading = false;
    c.shut = true;
  }
};

DashboardServer::DashboardServer(DashboardConfig config, std::string token)
    : config_(std::move(config)),
      listener_(std::make_unique<Listener>()),
      port_(bind_loopback(listener_->acceptor, config_.port)),
      guard_(std::move(token), port_),
      streams_(config_.max_streams) {}

DashboardServer::~DashboardServer() = default;

std::string DashboardServer::url() const { return guard_.origin() + "/?token=" + guard_.token(); }

void DashboardServer::run() {
  std::thread deadlines([this] { watch_deadlines(); });
  std::string failure;
  while (!stopping_) {
    tcp::socket socket(listener_->io);
    boost::system::error_code error;
    listener_->acceptor.accept(socket, error);
    if (stopping_) break;
    if (error == asio::error::no_descriptors || error == asio::error::no_buffer_space || error == asio::error::no_memory) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));  // until a connection ends; no busy loop
      continue;
    }
    if (error == asio::error::connection_aborted || error == asio::error::interrupted) continue;
    if (error) {
      failure = error.message();
      break;
    }
    std::unique_lock lock(listener_->mutex);
    ++listener_->threads;
    try {
      std::thread([this, c = std::make_unique<Connection>(std::move(socket))]() mutable {
        serve(*c);
        c.reset();  // the socket closed before run() may return and the io_context go
        std::lock_guard ended(listener_->mutex);
        --listener_->threads;
        listener_->changed.notify_all();
      }).detach();
    } catch (const std::system_error&) {  // no thread to be had (the user's process limit): this client waits for none
      --listener_->threads;
      lock.unlock();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  stopping_ = true;
  {
    std::unique_lock lock(listener_->mutex);
    for (Connection* c : listener_->open) listener_->shut(*c);
    listener_->changed.notify_all();
    listener_->changed.wait(lock, [&] { return listener_->threads == 0; });
  }
  deadlines.join();
  if (!failure.empty()) throw std::runtime_error("the dashboard's server stopped on an error: " + failure);
}

void DashboardServer::stop() {
  stopping_ = true;
  ::shutdown(listener_->acceptor.native_handle(), SHUT_RDWR);  // wakes the accept
  std::lock_guard lock(listener_->mutex);
  listener_->changed.notify_all();
}

void DashboardServer::watch_deadlines() {
  std::unique_lock lock(listener_->mutex);
  while (!stopping_) {
    const Clock::time_point now = Clock::now();
    for (Connection* c : listener_->open)
      if (c->deadline && *c->deadline < now) listener_->shut(*c);
    listener_->changed.wait_for(lock, std::chrono::milliseconds(100));
  }
}

// At max_connections, the connection that has waited longest for its request gives way; when
// none waits (all are answering or streaming), the new one is closed.
void DashboardServer::serve(Connection& c) {
  bool admitted = false;
  {
    std::lock_guard lock(listener_->mutex);
    Connection* longest = nullptr;
    if (static_cast<int>(listener_->open.size()) >= config_.max_connections)
      for (Connection* other : listener_->open)
        if (other->reading && (!longest || other->since < longest->since)) longest = other;
    if (longest) listener_->shut(*longest);
    admitted = longest || static_cast<int>(listener_->open.size()) < config_.max_connections;
    if (admitted) listener_->open.push_back(&c);
  }
  if (admitted) {
    try {
      while (!stopping_ && serve_request(c)) {
      }
    } catch (const std::exception&) {  // the connection's end, whatever it was
    }
  }
  std::lock_guard lock(listener_->mutex);
  listener_->open.remove(&c);
}

// A request read whole: no deadline while it is worked on (a flight takes a second or so),
// unless the connection was shut meanwhile (it gave its place): then it is not served.
bool DashboardServer::read_whole(Connection& c) {
  std::lock_guard lock(listener_->mutex);
  c.deadline.reset();
  c.reading = false;
  return !c.shut;
}

void DashboardServer::start_deadline(Connection& c, bool reading) {
  std::lock_guard lock(listener_->mutex);
  c.since = Clock::now();
  c.deadline = c.since + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(config_.request_deadline_s));
  c.reading = reading;
}

bool DashboardServer::serve_request(Connection& c) {
  start_deadline(c, true);
  http::request_parser<http::string_body> parser;
  parser.header_limit(kMaxHeadBytes);
  parser.body_limit(config_.max_body_bytes);
  boost::system::error_code error;
  http::read(c.socket, c.buffer, parser, error);
  if (error == http::error::body_limit) {
    write_reply(c,
                Reply::json({{"error", "a request body is at most " + std::to_string(config_.max_body_bytes) + " bytes"}}, 413),
                parser.get().version(), false);
    linger_until_read(c);
    return false;
  }
  if (error || !read_whole(c)) return false;  // closed, shut, or not HTTP
  const http::request<http::string_body>& req = parser.get();
  const std::string target(req.target());
  const std::string path = target.substr(0, target.find('?'));
  const std::string query = target.size() > path.size() ? target.substr(path.size() + 1) : "";
  const std::string method(req.method_string());
  const Verdict verdict = guard_.check({method, query_value(query, "token"), std::string(req[http::field::host]),
                                        std::string(req[http::field::origin]), std::string(req["Sec-Fetch-Site"])});
  if (!verdict.allowed())
    return write_reply(c, Reply::json({{"error", verdict.reason}}, verdict.status), req.version(), req.keep_alive());
  std::smatch job;
  if (method == "GET" && std::regex_match(path, job, kJobPath) && job[2] == "events") {
    stream_events(c, job[1], req.version());
    return false;
  }
  Reply reply;
  try {
    reply = route(method, path);
  } catch (...) {
    reply = Reply::error(std::current_exception());
  }
  return write_reply(c, std::move(reply), req.version(), req.keep_alive());
}

DashboardServer::Reply DashboardServer::route(const std::string& method, const std::string& path) {
  std::smatch m;
  if (method == "GET" && path == "/") return serve_asset("index.html");
  if (method == "GET" && std::regex_match(path, m, kAssetPath)) return serve_asset(m[1]);
  if (method == "GET" && path == "/api/jobs") return Reply::json(DaemonConnection(config_.socket).request({{"cmd", "list"}}));
  if (method == "POST" && std::regex_match(path, m, kJobPath) && m[2] != "events") {
    if (m[2] == "fly") return fly(m[1]);
    return Reply::json(DaemonConnection(config_.socket).request({{"cmd", m[2].str()}, {"job", m[1].str()}}));
  }
  return Reply::json({{"error", "no " + method + " " + path + " here"}}, 404);
}

bool DashboardServer::write_reply(Connection& c, Reply reply, unsigned version, bool keep_alive) {
  http::response<http::string_body> res{static_cast<http::status>(reply.status), version};
  add_safety_headers(res);
  res.set(http::field::content_type, reply.content_type);
  res.keep_alive(keep_alive);
  res.body() = std::move(reply.body);
  res.prepare_payload();
  start_deadline(c, false);
  boost::system::error_code error;
  http::write(c.socket, res, error);
  return !error && keep_alive;
}

// The reply sent, what the client still sends is read and dropped until it closes or the
// deadline passes: closing with its body unread would reset the connection and could wipe
// out the reply before the client reads it.
void DashboardServer::linger_until_read(Connection& c) {
  start_deadline(c, false);
  boost::system::error_code error;
  c.socket.shutdown(tcp::socket::shutdown_send, error);
  char drop[4096];
  while (!error) c.socket.read_some(asio::buffer(drop), error);
}

bool DashboardServer::write_all(Connection& c, const std::string& bytes) {
  start_deadline(c, false);
  boost::system::error_code error;
  asio::write(c.socket, asio::buffer(bytes), error);
  std::lock_guard lock(listener_->mutex);
  c.deadline.reset();  // a quiet stream waits for its next event without one
  return !error;
}

// index.html names its assets with kTokenPlaceholder in their query: the page it becomes
// carries this run's token in every URL it loads.
DashboardServer::Reply DashboardServer::serve_asset(const std::string& name) const {
  for (const DashboardAsset& a : dashboard_assets()) {
    if (a.name != name) continue;
    std::string body(a.body);
    if (name == "index.html")
      for (std::size_t at; (at = body.find(kTokenPlaceholder)) != std::string::npos;)
        body.replace(at, kTokenPlaceholder.size(), guard_.token());
    return {200, std::string(a.content_type), std::move(body)};
  }
  return Reply::json({{"error", "no asset " + name}}, 404);
}

// Server-Sent Events until the job ends, the daemon goes, the page leaves or the server stops.
void DashboardServer::stream_events(Connection& c, const std::string& job, unsigned version) {
  std::shared_ptr<void> slot = streams_.try_take();
  if (!slot) {
    write_reply(
        c, Reply::json({{"error", "too many event streams open (at most " + std::to_string(config_.max_streams) + ")"}}, 503),
        version, false);
    return;
  }
  std::optional<JobEvents> events;
  try {
    events.emplace(config_.socket, job);
  } catch (...) {  // a refusal (not_found) is the answer
    write_reply(c, Reply::error(std::current_exception()), version, false);
    return;
  }
  http::response<http::empty_body> head{http::status::ok, version};
  add_safety_headers(head);
  head.set(http::field::content_type, "text/event-stream");
  head.keep_alive(false);  // the stream ends with the connection
  http::response_serializer<http::empty_body> serializer{head};
  start_deadline(c, false);
  boost::system::error_code error;
  http::write_header(c.socket, serializer, error);
  while (!error && !stopping_) {
    std::string message;
    try {
      message = events->next(kStreamPollMs);
    } catch (const std::exception& e) {  // the daemon went away: the page is told, then the stream ends
      write_all(c, sse_message("failure", {{"error", e.what()}}));
      return;
    }
    if (message.empty() || !write_all(c, message)) return;
  }
}

DashboardServer::Reply DashboardServer::fly(const std::string& job) {
  std::unique_lock lock(flight_, std::try_to_lock);
  if (!lock) return Reply::json({{"error", "a flight is already running"}}, 409);
  const nlohmann::json record = DaemonConnection(config_.socket).request({{"cmd", "status"}, {"job", job}})["job"];
  return Reply::json(fly_best_policy(record, 1));
}

}  // namespace quadcrl::daemon
