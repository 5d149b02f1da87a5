#include "daemon/client/dashboard/request_guard.hpp"

#include <sys/random.h>

#include <cerrno>
#include <system_error>

namespace quadcrl::daemon {

namespace {

constexpr std::size_t kTokenBytes = 32;

// Compares in time independent of where the strings differ, so that timing tells nothing of
// how much of a guessed token was right.
bool same_secret(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char difference = 0;
  for (std::size_t i = 0; i < a.size(); ++i) difference |= static_cast<unsigned char>(a[i] ^ b[i]);
  return difference == 0;
}

Verdict refused(std::string reason) { return {403, std::move(reason)}; }

}  // namespace

std::string random_token() {
  unsigned char bytes[kTokenBytes];
  for (std::size_t got = 0; got < kTokenBytes;) {
    const ssize_t n = ::getrandom(bytes + got, kTokenBytes - got, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw std::system_error(errno, std::generic_category(), "getrandom (the dashboard's token)");
    got += static_cast<std::size_t>(n);
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string token;
  for (unsigned char b : bytes) {
    token += kHex[b >> 4];
    token += kHex[b & 15];
  }
  return token;
}

RequestGuard::RequestGuard(std::string token, int port) : token_(std::move(token)), port_(port) {}

std::string RequestGuard::origin() const { return std::string("http://127.0.0.1:").append(std::to_string(port_)); }

bool RequestGuard::is_own_host(std::string_view host) const {
  const std::string port = std::to_string(port_);
  for (std::string_view name : {"127.0.0.1:", "localhost:"})
    if (host.size() == name.size() + port.size() && host.starts_with(name) && host.ends_with(port)) return true;
  return false;
}

Verdict RequestGuard::check(const RequestFacts& r) const {
  if (!is_own_host(r.host)) return refused("Host must be 127.0.0.1:" + std::to_string(port_));
  if (!same_secret(r.token, token_)) return refused("missing or wrong token: open the URL quadcrl dashboard printed");
  // Origin is the scheme and Host the browser used: the same host name as Host.
  if (!r.origin.empty() && r.origin != "http://" + r.host) return refused("cross-origin request from " + r.origin);
  const bool navigation = r.fetch_site == "none";  // the user typed or pasted the URL
  if (!r.fetch_site.empty() && r.fetch_site != "same-origin" && !(navigation && r.method == "GET"))
    return refused("cross-site request (Sec-Fetch-Site: " + r.fetch_site + ")");
  if (r.method != "GET" && r.origin.empty()) return refused(r.method + " without Origin");
  return {};
}

}  // namespace quadcrl::daemon
