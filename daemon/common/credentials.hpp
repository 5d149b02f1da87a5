// Who a client is, and acting as that client: both daemons open every file a client names —
// and quadcrld runs a client's job — with the client's uid, gid and groups, so that a client
// reaches through a daemon only what it could reach itself (docs/service.md, "Security").
//
// A daemon running as root switches to the client; one that is not root cannot, and acts as
// itself (for its own user and for root, that is the same trust).
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace quadcrl::daemon {

struct Credentials {
  uid_t uid = 0;
  gid_t gid = 0;
  std::vector<gid_t> groups;  // supplementary
  bool in_group(gid_t g) const;
  bool operator==(const Credentials&) const = default;
};

nlohmann::json to_json(const Credentials& c);
Credentials credentials_from_json(const nlohmann::json& j);  // throws nlohmann::json::exception

// The peer of a connected Unix socket, as it was when it connected (SO_PEERCRED,
// SO_PEERGROUPS). Throws std::system_error.
Credentials peer_credentials(int fd);
// This process's own.
Credentials own_credentials();

// The --admin-group: its members may also stop the daemon (and, for quadcrld, act on anyone's
// jobs). The group's id, or kNoGroup for an empty name; throws std::invalid_argument for a
// group that does not exist.
inline constexpr gid_t kNoGroup = static_cast<gid_t>(-1);
gid_t admin_group_id(const std::string& name);
// The daemon's own user, root, or a member (primary or supplementary) of `admin_group`.
bool is_admin(const Credentials& peer, gid_t admin_group);

// Whether acting as `c` means switching users: this process is root and `c` is not.
bool switches_to(const Credentials& c);

// Drops this process to `c` for good: groups, then gid, then uid, and checks that root cannot
// be regained. Returns 0 or the errno of the step that failed (EPERM if root came back).
// Async-signal-safe: callable in the child of a multi-threaded fork.
int drop_to(const Credentials& c);

// A descriptor, closed when it goes out of scope.
class OwnedFd {
 public:
  explicit OwnedFd(int fd = -1) : fd_(fd) {}
  ~OwnedFd();
  OwnedFd(OwnedFd&& other) noexcept : fd_(std::exchange(other.fd_, -1)) {}
  OwnedFd& operator=(OwnedFd&& other) noexcept;
  int get() const { return fd_; }

 private:
  int fd_;
};

// A client-named file that cannot be opened as the client: missing, not a regular file, or
// not readable by it — one message for all, so that the error tells the client nothing it
// could not learn by trying itself.
struct UnreadableFile : std::runtime_error {
  explicit UnreadableFile(const std::filesystem::path& path);
};

// Opens `path` (a regular file) read-only as `c`: when switches_to(c), in a short-lived child
// that drops to `c` and hands the descriptor back (SCM_RIGHTS); otherwise directly. Returns
// a close-on-exec descriptor; throws UnreadableFile.
OwnedFd open_as(const Credentials& c, const std::filesystem::path& path);

// Up to `max_bytes` of an open file from `offset` on (fewer at its end or at a read error).
std::string read_at(const OwnedFd& fd, std::uintmax_t offset, std::size_t max_bytes);
// The same into `into`; returns how many bytes it read.
std::size_t read_into(const OwnedFd& fd, std::uintmax_t offset, std::span<char> into);
std::uintmax_t file_size(const OwnedFd& fd);  // throws std::system_error

}  // namespace quadcrl::daemon
