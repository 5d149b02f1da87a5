// The dashboard's server in-process, without a daemon (its socket does not exist): what it
// refuses before it would ask the daemon, its bounds and its headers.
#include "daemon/client/dashboard/dashboard_server.hpp"

#include <httplib.h>

#include <thread>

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
