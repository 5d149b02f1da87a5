#include "daemon/common/credentials.hpp"

#include <fcntl.h>
#include <grp.h>
#include <linux/close_range.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <system_error>

namespace quadcrl::daemon {

namespace {

constexpr int kOpenTimeoutMs = 5000;  // a hung file system must not hold the daemon longer
constexpr int kMaxGroups = 256;       // the first guess at a peer's supplementary groups

[[noreturn]] void throw_errno(const std::string& what) { throw std::system_error(errno, std::generic_category(), what); }

// A regular file, opened without blocking on a FIFO and without becoming a controlling tty.
int open_regular(const char* path) {
  const int fd = ::open(path, O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return -1;
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// The child's side: drops to `c`, opens the file and sends the descriptor (or nothing) back.
[[noreturn]] void open_in_child(const Credentials& c, const char* path, int channel) {
  if (channel > 3) ::close_range(3, static_cast<unsigned>(channel) - 1, 0);
  ::close_range(static_cast<unsigned>(channel) + 1, ~0U, 0);
  const int fd = drop_to(c) == 0 ? open_regular(path) : -1;
  char byte = fd >= 0 ? 1 : 0;
  iovec data{&byte, 1};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
  msghdr message{};
  message.msg_iov = &data;
  message.msg_iovlen = 1;
  if (fd >= 0) {
    message.msg_control = control;
    message.msg_controllen = sizeof control;
    cmsghdr* header = CMSG_FIRSTHDR(&message);
    header->cmsg_level = SOL_SOCKET;
    header->cmsg_type = SCM_RIGHTS;
    header->cmsg_len = CMSG_LEN(sizeof(int));
    std::memcpy(CMSG_DATA(header), &fd, sizeof fd);
  }
  ::_exit(::sendmsg(channel, &message, MSG_NOSIGNAL) == 1 ? 0 : 1);
}

// The descriptor the child sent, or -1 (it failed, died or took too long).
int receive_descriptor(int channel) {
  pollfd p{channel, POLLIN, 0};
  if (::poll(&p, 1, kOpenTimeoutMs) <= 0) return -1;
  char byte = 0;
  iovec data{&byte, 1};
  alignas(cmsghdr) char control[CMSG_SPACE(sizeof(int))] = {};
  msghdr message{};
  message.msg_iov = &data;
  message.msg_iovlen = 1;
  message.msg_control = control;
  message.msg_controllen = sizeof control;
  if (::recvmsg(channel, &message, MSG_CMSG_CLOEXEC) != 1 || byte != 1) return -1;
  const cmsghdr* header = CMSG_FIRSTHDR(&message);
  if (!header || header->cmsg_type != SCM_RIGHTS || header->cmsg_len != CMSG_LEN(sizeof(int))) return -1;
  int fd = -1;
  std::memcpy(&fd, CMSG_DATA(header), sizeof fd);
  return fd;
}

int open_in_child_as(const Credentials& c, const std::filesystem::path& path) {
  int channel[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, channel) != 0) throw_errno("socketpair");
  const pid_t child = ::fork();
  if (child < 0) {
    const int e = errno;
    ::close(channel[0]);
    ::close(channel[1]);
    throw std::system_error(e, std::generic_category(), "fork");
  }
  if (child == 0) open_in_child(c, path.c_str(), channel[1]);
  ::close(channel[1]);
  const int fd = receive_descriptor(channel[0]);
  ::close(channel[0]);
  ::kill(child, SIGKILL);  // done, or stuck in open()
  while (::waitpid(child, nullptr, 0) < 0 && errno == EINTR) {
  }
  return fd;
}

// A daemon run by systemd (which sets INVOCATION_ID) under the shipped units sees a /tmp of
// its own and no /home: a client's file there looks missing to it, whoever may read it.
std::string sandbox_hint(const std::filesystem::path& path) {
  if (!std::getenv("INVOCATION_ID")) return "";
  for (const char* hidden : {"/tmp/", "/var/tmp/", "/home/", "/root/", "/run/user/"})
    if (path.string().starts_with(hidden))
      return "; this daemon runs under systemd, whose unit (PrivateTmp=, ProtectHome=) hides " +
             std::string(hidden, std::strlen(hidden) - 1) + " from it: put the file elsewhere, e.g. /srv or /var/lib/quadcrl";
  return "";
}

}  // namespace

bool Credentials::in_group(gid_t g) const { return gid == g || std::find(groups.begin(), groups.end(), g) != groups.end(); }

nlohmann::json to_json(const Credentials& c) { return {{"uid", c.uid}, {"gid", c.gid}, {"groups", c.groups}}; }

Credentials credentials_from_json(const nlohmann::json& j) {
  return {j.at("uid").get<uid_t>(), j.at("gid").get<gid_t>(), j.at("groups").get<std::vector<gid_t>>()};
}

Credentials peer_credentials(int fd) {
  ucred peer{};
  socklen_t size = sizeof peer;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &peer, &size) != 0) throw_errno("SO_PEERCRED");
  std::vector<gid_t> groups(kMaxGroups);
  socklen_t groups_size = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &groups_size) != 0) {
    // More groups than the first guess: the kernel says how many (at most NGROUPS_MAX).
    if (errno != ERANGE) throw_errno("SO_PEERGROUPS");
    groups.resize(groups_size / sizeof(gid_t));
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &groups_size) != 0) throw_errno("SO_PEERGROUPS");
  }
  groups.resize(groups_size / sizeof(gid_t));
  return {peer.uid, peer.gid, groups};
}

Credentials own_credentials() {
  std::vector<gid_t> groups(static_cast<std::size_t>(std::max(::getgroups(0, nullptr), 0)));
  const int n = ::getgroups(static_cast<int>(groups.size()), groups.data());
  if (n < 0) throw_errno("getgroups");
  groups.resize(static_cast<std::size_t>(n));
  return {::geteuid(), ::getegid(), groups};
}

gid_t admin_group_id(const std::string& name) {
  if (name.empty()) return kNoGroup;
  const group* g = ::getgrnam(name.c_str());
  if (!g) throw std::invalid_argument("--admin-group: group '" + name + "' does not exist");
  return g->gr_gid;
}

bool is_admin(const Credentials& peer, gid_t admin_group) {
  return peer.uid == ::geteuid() || peer.uid == 0 || (admin_group != kNoGroup && peer.in_group(admin_group));
}

bool switches_to(const Credentials& c) { return ::geteuid() == 0 && c.uid != 0; }

int drop_to(const Credentials& c) {
  if (::setgroups(c.groups.size(), c.groups.data()) != 0 || ::setresgid(c.gid, c.gid, c.gid) != 0 ||
      ::setresuid(c.uid, c.uid, c.uid) != 0)
    return errno;
  uid_t real, effective, saved;
  if (::getresuid(&real, &effective, &saved) != 0 || real != c.uid || effective != c.uid || saved != c.uid) return EPERM;
  if (c.uid != 0 && ::setuid(0) == 0) return EPERM;  // root must be gone for good
  return 0;
}

UnreadableFile::UnreadableFile(const std::filesystem::path& path)
    : std::runtime_error("cannot read " + path.string() + " (missing, not a regular file, or not readable by you)" +
                         sandbox_hint(path)) {}

std::uintmax_t file_size(const OwnedFd& fd) {
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) throw_errno("fstat");
  return static_cast<std::uintmax_t>(st.st_size);
}

OwnedFd::~OwnedFd() {
  if (fd_ >= 0) ::close(fd_);
}

OwnedFd& OwnedFd::operator=(OwnedFd&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

OwnedFd open_as(const Credentials& c, const std::filesystem::path& path) {
  const int fd = switches_to(c) ? open_in_child_as(c, path) : open_regular(path.c_str());
  if (fd < 0) throw UnreadableFile(path);
  return OwnedFd(fd);
}

std::size_t read_into(const OwnedFd& fd, std::uintmax_t offset, std::span<char> into) {
  std::size_t got = 0;
  while (got < into.size()) {
    const ssize_t n = ::pread(fd.get(), into.data() + got, into.size() - got, static_cast<off_t>(offset + got));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  return got;
}

std::string read_at(const OwnedFd& fd, std::uintmax_t offset, std::size_t max_bytes) {
  std::string bytes(max_bytes, '\0');
  bytes.resize(read_into(fd, offset, bytes));
  return bytes;
}

}  // namespace quadcrl::daemon
