// Who may use the dashboard's HTTP server: only the page the dashboard served, in the browser
// of whoever started it. The server listens on 127.0.0.1, where every local user and every
// web page the browser opens can reach it; so each request must carry the run's random token
// (other local users never see it: it is printed to the invoking user's terminal), must name
// the dashboard itself as its Host (a DNS-rebinding page names its own host), and — when the
// browser says where it comes from (Origin, Sec-Fetch-Site) — must come from the dashboard's
// own origin. POSTs (cancel, checkpoint, fly) must say so: a browser always sends Origin with
// a POST, so one without it did not come from a browser page of ours.
//
// Pure functions of the request's parts; thread-safe (RequestGuard is immutable once made).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace quadcrl::daemon {

// 32 random bytes from getrandom(2), as 64 hex digits. Throws std::system_error.
std::string random_token();

// The parts of an HTTP request the guard looks at; an absent header is empty.
struct RequestFacts {
  std::string method;      // "GET", "POST", ...
  std::string token;       // the `token` query parameter
  std::string host;        // Host
  std::string origin;      // Origin
  std::string fetch_site;  // Sec-Fetch-Site
};

struct Verdict {
  int status = 200;    // 200 allowed; 403 refused
  std::string reason;  // why it was refused (the response body)
  bool allowed() const { return status == 200; }
};

class RequestGuard {
 public:
  RequestGuard(std::string token, int port);

  Verdict check(const RequestFacts& request) const;
  const std::string& token() const { return token_; }
  // The page's own origin: http://127.0.0.1:PORT.
  std::string origin() const;

 private:
  bool is_own_host(std::string_view host) const;
  std::string token_;
  int port_;
};

}  // namespace quadcrl::daemon
