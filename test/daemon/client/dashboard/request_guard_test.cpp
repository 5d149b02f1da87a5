#include "daemon/client/dashboard/request_guard.hpp"

#include <set>

#include <gtest/gtest.h>

#include "daemon/client/dashboard/stream_slots.hpp"

namespace {

using quadcrl::daemon::random_token;
using quadcrl::daemon::RequestFacts;
using quadcrl::daemon::RequestGuard;
using quadcrl::daemon::StreamSlots;

const std::string kToken = std::string(64, 'a');
const RequestGuard kGuard(kToken, 8080);

// What the dashboard's own page sends: a fetch from http://127.0.0.1:8080.
RequestFacts own_page(std::string method = "GET") {
  return {std::move(method), kToken, "127.0.0.1:8080", "http://127.0.0.1:8080", "same-origin"};
}

TEST(DashboardToken, Is64HexDigitsAndNewEachTime) {
  std::set<std::string> seen;
  for (int i = 0; i < 20; ++i) {
    const std::string t = random_token();
    EXPECT_EQ(t.size(), 64u);
    EXPECT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos) << t;
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 20u);
}

TEST(RequestGuard, AllowsTheOwnPageAndTheTypedUrl) {
  EXPECT_TRUE(kGuard.check(own_page()).allowed());
  EXPECT_TRUE(kGuard.check(own_page("POST")).allowed());
  EXPECT_TRUE(kGuard.check({"GET", kToken, "127.0.0.1:8080", "", "none"}).allowed());  // typed into the address bar
  EXPECT_TRUE(kGuard.check({"GET", kToken, "127.0.0.1:8080", "", ""}).allowed());      // curl, an older browser
  EXPECT_TRUE(kGuard.check({"GET", kToken, "localhost:8080", "http://localhost:8080", "same-origin"}).allowed());
  EXPECT_EQ(kGuard.origin(), "http://127.0.0.1:8080");
}

TEST(RequestGuard, RefusesAWrongOrMissingToken) {
  for (const std::string& token : {std::string(), std::string(64, 'b'), kToken.substr(1), kToken + "a", std::string("a")}) {
    RequestFacts r = own_page();
    r.token = token;
    const auto verdict = kGuard.check(r);
    EXPECT_EQ(verdict.status, 403) << token;
    EXPECT_NE(verdict.reason.find("token"), std::string::npos) << verdict.reason;
  }
}

TEST(RequestGuard, RefusesATokenWrongInAnyOneDigit) {
  for (std::size_t i = 0; i < kToken.size(); ++i) {
    RequestFacts r = own_page();
    r.token[i] = 'b';
    EXPECT_EQ(kGuard.check(r).status, 403) << "digit " << i;
  }
}

TEST(RequestGuard, RefusesAnotherHostAsDnsRebindingSends) {
  for (const char* host :
       {"evil.example:8080", "127.0.0.1:8081", "127.0.0.1", "127.0.0.1:80800", "localhost", "", "[::1]:8080"}) {
    RequestFacts r = own_page();
    r.host = host;
    EXPECT_EQ(kGuard.check(r).status, 403) << host;
  }
}

TEST(RequestGuard, RefusesOtherOriginsAndCrossSiteRequests) {
  for (const char* origin :
       {"http://evil.example", "null", "http://127.0.0.1:8081", "https://127.0.0.1:8080", "http://localhost:8080"}) {
    RequestFacts r = own_page("POST");
    r.origin = origin;
    EXPECT_EQ(kGuard.check(r).status, 403) << origin;
  }
  for (const char* site : {"cross-site", "same-site"}) {
    RequestFacts r = own_page("POST");
    r.fetch_site = site;
    EXPECT_EQ(kGuard.check(r).status, 403) << site;
    r.method = "GET";
    EXPECT_EQ(kGuard.check(r).status, 403) << site;
  }
  RequestFacts navigated_post = own_page("POST");
  navigated_post.fetch_site = "none";
  EXPECT_EQ(kGuard.check(navigated_post).status, 403);
}

TEST(RequestGuard, RefusesAPostWithoutOrigin) {
  RequestFacts r = own_page("POST");
  r.origin.clear();
  const auto verdict = kGuard.check(r);
  EXPECT_EQ(verdict.status, 403);
  EXPECT_EQ(verdict.reason, "POST without Origin");
}

TEST(StreamSlots, GivesAtMostItsCapacityAndTakesThemBack) {
  StreamSlots slots(2);
  auto a = slots.try_take(), b = slots.try_take();
  EXPECT_TRUE(a && b);
  EXPECT_FALSE(slots.try_take());
  auto copy = a;
  a.reset();
  EXPECT_FALSE(slots.try_take());  // a copy still holds it
  copy.reset();
  EXPECT_EQ(slots.used(), 1);
  EXPECT_TRUE(slots.try_take());
  EXPECT_FALSE(StreamSlots(0).try_take());
}

}  // namespace
