// The dashboard's server in-process, without a daemon (its socket does not exist): what it
// refuses before it would ask the daemon, its bounds and its headers.
#include "daemon/client/dashboard/dashboard_server.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <httplib.h>

#include <cerrno>
#include <chrono>
#include <cstdint>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

using quadcrl::daemon::DashboardConfig;
using quadcrl::daemon::DashboardServer;

const std::string kToken(64, 'c');

class DashboardServerTest : public ::testing::Test {
 protected:
  DashboardServerTest() : server_(config(), kToken), client_("127.0.0.1", server_.port()) {
    serving_ = std::thread([this] { server_.run(); });
  }
  ~DashboardServerTest() override {
    server_.stop();
    serving_.join();
  }
  static DashboardConfig config() {
    DashboardConfig c;
    c.socket = "/nonexistent/quadcrld.sock";
    c.port = 0;
    c.max_streams = 0;  // every event stream is one too many
    c.max_body_bytes = 64;
    return c;
  }
  std::string own_origin() const { return "http://127.0.0.1:" + std::to_string(server_.port()); }
  int post(const std::string& path, const httplib::Headers& headers, const std::string& body = "") {
    const auto r = client_.Post(path.c_str(), headers, body, "text/plain");
    return r ? r->status : -1;
  }

  DashboardServer server_;
  httplib::Client client_;
  std::thread serving_;
};

TEST_F(DashboardServerTest, ServesThePageWithItsTokenInEveryAssetUrl) {
  const auto r = client_.Get(("/?token=" + kToken).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_EQ(r->body.find("__TOKEN__"), std::string::npos);
  EXPECT_NE(r->body.find("/assets/uPlot.iife.min.js?token=" + kToken), std::string::npos);
  EXPECT_EQ(r->get_header_value("X-Frame-Options"), "DENY");
  EXPECT_EQ(r->get_header_value("Cache-Control"), "no-store");
  EXPECT_EQ(r->get_header_value("Referrer-Policy"), "no-referrer");
  EXPECT_NE(r->get_header_value("Content-Security-Policy").find("default-src 'self'"), std::string::npos);
  const auto script = client_.Get(("/assets/uPlot.iife.min.js?token=" + kToken).c_str());
  ASSERT_TRUE(script);
  EXPECT_EQ(script->status, 200);
  EXPECT_NE(script->body.find("uPlot"), std::string::npos);
  EXPECT_EQ(client_.Get(("/assets/missing.js?token=" + kToken).c_str())->status, 404);
  EXPECT_EQ(server_.url(), own_origin() + "/?token=" + kToken);
}

TEST_F(DashboardServerTest, RefusesEveryPathWithoutTheToken) {
  for (const std::string path :
       {"/", "/assets/dashboard.js", "/api/jobs", "/api/jobs/job-1/events", "/nothing", "/api/jobs?token=x"}) {
    const auto r = client_.Get(path.c_str());
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 403) << path;
    EXPECT_NE(r->body.find("token"), std::string::npos) << r->body;
  }
  EXPECT_EQ(post("/api/jobs/job-1/cancel", {{"Origin", own_origin()}}), 403);
}

TEST_F(DashboardServerTest, RefusesAnotherHostAndAnotherOrigin) {
  const std::string jobs = "/api/jobs?token=" + kToken;
  EXPECT_EQ(client_.Get(jobs.c_str(), {{"Host", "evil.example:" + std::to_string(server_.port())}})->status, 403);
  EXPECT_EQ(client_.Get(jobs.c_str(), {{"Origin", "http://evil.example"}})->status, 403);
  EXPECT_EQ(client_.Get(jobs.c_str(), {{"Sec-Fetch-Site", "cross-site"}})->status, 403);
  const std::string cancel = "/api/jobs/job-1/cancel?token=" + kToken;
  EXPECT_EQ(post(cancel, {{"Origin", "http://evil.example"}}), 403);
  EXPECT_EQ(post(cancel, {}), 403);  // no Origin: not from a browser page of ours
  EXPECT_EQ(post(cancel, {{"Origin", own_origin()}, {"Sec-Fetch-Site", "cross-site"}}), 403);
}

TEST_F(DashboardServerTest, AnAllowedRequestReachesForTheDaemon) {
  const auto r =
      client_.Get(("/api/jobs?token=" + kToken).c_str(), {{"Origin", own_origin()}, {"Sec-Fetch-Site", "same-origin"}});
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 502);
  EXPECT_NE(nlohmann::json::parse(r->body)["error"].get<std::string>().find("/nonexistent/quadcrld.sock"), std::string::npos)
      << r->body;
  EXPECT_EQ(post("/api/jobs/job-1/checkpoint?token=" + kToken, {{"Origin", own_origin()}}), 502);
}

TEST_F(DashboardServerTest, BoundsBodiesStreamsAndJobIds) {
  EXPECT_EQ(post("/api/jobs/job-1/cancel?token=" + kToken, {{"Origin", own_origin()}}, std::string(65, 'x')), 413);
  EXPECT_EQ(client_.Get(("/api/jobs/job-1/events?token=" + kToken).c_str())->status, 503);
  for (const std::string job : {"job-1%2F..%2Fx", "JOB-1", "job-", "x"})
    EXPECT_EQ(client_.Get(("/api/jobs/" + job + "/events?token=" + kToken).c_str())->status, 404) << job;
  EXPECT_EQ(post("/api/jobs/job-1/shutdown?token=" + kToken, {{"Origin", own_origin()}}), 404);
}

// A TCP connection to 127.0.0.1:port.
int connect_to(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in at{};
  at.sin_family = AF_INET;
  at.sin_port = htons(static_cast<std::uint16_t>(port));
  at.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::connect(fd, reinterpret_cast<const sockaddr*>(&at), sizeof at), 0);
  return fd;
}

// Whether the server has closed the connection (an end of file or a reset is there to read).
bool closed_by_server(int fd) {
  char byte;
  const ssize_t n = ::recv(fd, &byte, 1, MSG_DONTWAIT);
  return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK);
}

// Clients that trickle a request's head, one line every 0.3 s as a slowloris sends it, for
// 3 s, while the page is asked for every 0.3 s; returns how often it was served, and whether
// the server had closed every trickling client by the end.
struct Trickled {
  int served = 0;
  bool all_closed = true;
};
Trickled trickle(const DashboardConfig& c, int clients) {
  DashboardServer server(c, kToken);
  std::thread serving([&] { server.run(); });
  const std::string head = "GET /?token=" + kToken + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(server.port()) + "\r\n";
  std::vector<int> slow;
  for (int k = 0; k < clients; ++k) {
    slow.push_back(connect_to(server.port()));
    ::send(slow.back(), head.data(), head.size(), MSG_NOSIGNAL);
  }
  // Until the server holds them all: a page asked for earlier would be the oldest in wait.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  httplib::Client client("127.0.0.1", server.port());
  client.set_read_timeout(2, 0);
  Trickled t;
  for (int tick = 0; tick < 10; ++tick) {
    for (const int fd : slow) ::send(fd, "X-Slow: 1\r\n", 11, MSG_NOSIGNAL | MSG_DONTWAIT);
    const auto page = client.Get(("/?token=" + kToken).c_str());
    t.served += page && page->status == 200;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  for (const int fd : slow) {
    t.all_closed = t.all_closed && closed_by_server(fd);
    ::close(fd);
  }
  server.stop();
  serving.join();
  return t;
}

DashboardConfig trickle_config(int max_connections, double request_deadline_s) {
  DashboardConfig c;
  c.socket = "/nonexistent/quadcrld.sock";
  c.port = 0;
  c.max_connections = max_connections;
  c.request_deadline_s = request_deadline_s;
  return c;
}

// Each trickling client is closed at its request deadline, however it trickles.
TEST(DashboardServer, TricklingClientsAreClosedAtTheirRequestDeadline) {
  const Trickled t = trickle(trickle_config(64, 1.5), 12);
  EXPECT_EQ(t.served, 10) << "the page was not served while clients trickled";
  EXPECT_TRUE(t.all_closed) << "a trickling client is still connected 3 s after its 1.5-s deadline";
}

// Trickling clients holding every connection (their deadline far off) lock no one out: the one
// that has waited longest for its request gives way to a new client.
TEST(DashboardServer, TricklingClientsHoldingEveryConnectionGiveWayToNewOnes) {
  const Trickled t = trickle(trickle_config(4, 60), 4);
  EXPECT_EQ(t.served, 10) << "the page was not served while trickling clients held every connection";
}

TEST(DashboardServer, NamesThePortItCannotListenOn) {
  DashboardConfig c;
  c.port = 0;
  DashboardServer first(c);
  c.port = first.port();
  try {
    DashboardServer second(c);
    FAIL() << "a second server listened on the same port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("127.0.0.1:" + std::to_string(c.port)), std::string::npos) << e.what();
  }
}

}  // namespace
