// What the end-to-end tests of the binaries share: a line-protocol connection, starting a
// daemon (with an environment), reading files, finding a process's children (the workers of a
// job, to kill one), waiting for a process to end, and being another user (a daemon's client
// that is not root).
#pragma once

#include <grp.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace quadcrl::test {

inline std::string file_text(const std::filesystem::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// An empty temporary folder for one test, unique to this process ("<name>_<pid>").
inline std::filesystem::path fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

class Connection {
 public:
  explicit Connection(const std::string& socket) {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    socket.copy(a.sun_path, sizeof a.sun_path - 1);
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    connected_ = ::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0;
  }
  ~Connection() { ::close(fd_); }
  bool connected() const { return connected_; }

  bool send_raw(const std::string& bytes) {
    for (std::size_t sent = 0; sent < bytes.size();) {
      const ssize_t n = ::send(fd_, bytes.data() + sent, bytes.size() - sent, MSG_NOSIGNAL);
      if (n <= 0) return false;
      sent += static_cast<std::size_t>(n);
    }
    return true;
  }

  // The next line as JSON; a null json if the daemon closed the connection or was silent.
  nlohmann::json reply(double timeout_s = 30) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    std::size_t end;
    while ((end = buffer_.find('\n')) == std::string::npos) {
      pollfd p{fd_, POLLIN, 0};
      if (std::chrono::steady_clock::now() > deadline || ::poll(&p, 1, 100) < 0) return nullptr;
      if (!(p.revents & (POLLIN | POLLHUP))) continue;
      char chunk[65536];
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
      if (n <= 0) return nullptr;
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
    const std::string line = buffer_.substr(0, end);
    buffer_.erase(0, end + 1);
    return nlohmann::json::parse(line);
  }

  nlohmann::json request(nlohmann::json r) {
    r["v"] = 1;
    return send_raw(r.dump() + "\n") ? reply() : nlohmann::json(nullptr);
  }

  // Ends what this side sends; the daemon's replies still come.
  void half_close() { ::shutdown(fd_, SHUT_WR); }

  // Whether the daemon closes the connection within `timeout_s`, seen without reading
  // anything of what it sent (reading would make room for a daemon that waits for it).
  bool hung_up_within(double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < deadline) {
      pollfd p{fd_, 0, 0};  // POLLHUP is reported unasked
      if (::poll(&p, 1, 100) > 0 && (p.revents & POLLHUP)) return true;
    }
    return false;
  }

  // Whether the daemon closes the connection within `timeout_s`; what it sent until then is
  // read and discarded.
  bool closed_within(double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    for (char chunk[65536]; std::chrono::steady_clock::now() < deadline;) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      if (::recv(fd_, chunk, sizeof chunk, 0) <= 0) return true;
    }
    return false;
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
  std::string buffer_;
};

// An error reply's code and message; empty for anything else (an "ok" reply, no reply).
inline std::string reply_error_code(const nlohmann::json& r) {
  return r.is_object() && r.contains("error") ? r["error"].value("code", "") : "";
}
inline std::string reply_error_message(const nlohmann::json& r) {
  return r.is_object() && r.contains("error") ? r["error"].value("message", "") : "";
}

// Starts a program (args[0]: its path) with stderr into `log`; returns its pid.
inline pid_t spawn(std::vector<std::string> args, const std::filesystem::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen(log.c_str(), "a", stderr);
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return pid;
}

// A started program; SIGTERM-ed and reaped when it goes out of scope.
class Process {
 public:
  Process() = default;
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process() {
    if (pid_ > 0) stop();
  }
  void start(std::vector<std::string> args, const std::filesystem::path& log) { pid_ = spawn(std::move(args), log); }
  int stop() {
    ::kill(pid_, SIGTERM);
    return wait();
  }
  void signal(int sig) { ::kill(pid_, sig); }
  pid_t pid() const { return pid_; }
  void kill9() {
    ::kill(pid_, SIGKILL);
    wait();
  }
  int wait() {  // its wait status
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = 0;
    return status;
  }

 private:
  pid_t pid_ = 0;
};

// Sets an environment variable for the programs started while it lives (e.g.
// QUADCRL_CRASH_AT, see faults/crash_point.hpp), then removes it.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const std::string& name, const std::string& value) : name_(name) { ::setenv(name.c_str(), value.c_str(), 1); }
  ScopedEnvironment(const ScopedEnvironment&) = delete;
  ScopedEnvironment& operator=(const ScopedEnvironment&) = delete;
  ~ScopedEnvironment() { ::unsetenv(name_.c_str()); }

 private:
  std::string name_;
};

// Whether `pid` is gone (or a zombie) within `seconds`: processes that die on their own, like
// workers whose parent died (PR_SET_PDEATHSIG), are given a moment.
inline bool exits_within(pid_t pid, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  for (;;) {
    const std::string stat = file_text("/proc/" + std::to_string(pid) + "/stat");
    const auto close = stat.rfind(')');
    if (close == std::string::npos || stat.compare(close + 2, 1, "Z") == 0) return true;
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// Waits until something accepts connections on `socket`; false after `seconds`.
inline bool wait_for_socket(const std::string& socket, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!Connection(socket).connected())
    if (std::chrono::steady_clock::now() > deadline)
      return false;
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return true;
}

// Waits until a daemon answers on `socket` (any reply line: a stale socket file or one a
// dying process still holds may accept a connection that no one answers); false after `seconds`.
inline bool wait_for_answer(const std::string& socket, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < deadline) {
    Connection c(socket);
    if (c.connected() && c.send_raw("{}\n") && !c.reply(1).is_null()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// The paths under `root` (itself included) that other users may read, write or enter.
inline std::vector<std::string> open_to_others(const std::filesystem::path& root) {
  std::vector<std::string> open;
  const auto check = [&](const std::filesystem::path& p) {
    std::error_code error;
    const std::filesystem::file_status status = std::filesystem::status(p, error);
    // A file renamed away since it was listed (a temporary of a save in flight) is no one's.
    if (!std::filesystem::exists(status)) return;
    if ((status.permissions() & std::filesystem::perms::others_all) != std::filesystem::perms::none) open.push_back(p.string());
  };
  check(root);
  for (const auto& entry : std::filesystem::recursive_directory_iterator(root)) check(entry.path());
  return open;
}

// Runs `client` in a child process as `uid` with gid 65534 (nogroup) and `groups` as its
// supplementary groups, and returns what it returned ("switch failed" if it could not
// switch). Needs root.
inline std::string as_user(uid_t uid, const std::vector<gid_t>& groups, const std::function<std::string()>& client) {
  int out[2];
  if (::pipe(out) != 0) return "pipe failed";
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(out[0]);
    const bool switched = ::setgroups(groups.size(), groups.data()) == 0 && ::setresgid(65534, 65534, 65534) == 0 &&
                          ::setresuid(uid, uid, uid) == 0;
    const std::string result = switched ? client() : "switch failed";
    for (std::size_t sent = 0; sent < result.size();) {
      const ssize_t n = ::write(out[1], result.data() + sent, result.size() - sent);
      if (n <= 0) break;
      sent += static_cast<std::size_t>(n);
    }
    ::_exit(0);
  }
  ::close(out[1]);
  std::string result;
  char chunk[4096];
  for (ssize_t n; (n = ::read(out[0], chunk, sizeof chunk)) > 0;) result.append(chunk, static_cast<std::size_t>(n));
  ::close(out[0]);
  ::waitpid(child, nullptr, 0);
  return result;
}

// As nobody (uid and gid 65534).
inline std::string as_nobody(const std::vector<gid_t>& groups, const std::function<std::string()>& client) {
  return as_user(65534, groups, client);
}

// The peak resident memory of a process (VmHWM), in KiB; -1 if it cannot be read.
inline long peak_rss_kib(pid_t pid) {
  std::istringstream status(file_text("/proc/" + std::to_string(pid) + "/status"));
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

inline std::vector<pid_t> children_of(pid_t parent) {
  std::vector<pid_t> out;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string stat = file_text(entry.path() / "stat");
    const auto close = stat.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream fields(stat.substr(close + 2));
    std::string state;
    pid_t ppid = 0;
    fields >> state >> ppid;
    if (ppid == parent) out.push_back(std::stoi(name));
  }
  return out;
}

}  // namespace quadcrl::test
