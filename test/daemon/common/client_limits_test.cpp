// Both daemons' socket side (daemon/common/line_server.hpp) against hostile clients, end to
// end with the real quadcrld and soiamd: connections that trickle a request line byte by
// byte neither lock out another user nor their own user's next request, and are closed at
// the line deadline however they trickle; at the descriptor limit a new client is told
// `busy` and the daemon does not spin; a line over the limit and a client that never reads
// its replies end their connections.
#include <grp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test/daemon/process_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using quadcrl::test::Connection;
using quadcrl::test::file_text;
using Clock = std::chrono::steady_clock;

// A daemon as these tests start it: its program, the options that give it its own state in
// a test folder, and a command it answers with "ok": true.
struct DaemonKind {
  std::string name;
  std::vector<std::string> (*state_options)(const fs::path& dir);
  std::string command;
  std::size_t max_line_bytes;
};

const DaemonKind kQuadcrld{"quadcrld",
                           [](const fs::path& dir) {
                             return std::vector<std::string>{"--state-dir", (dir / "state").string()};
                           },
                           "list", 65536};
const DaemonKind kSoiamd{"soiamd",
                         [](const fs::path& dir) {
                           return std::vector<std::string>{"--memory", (dir / "memory.soim").string(), "--save-every", "0"};
                         },
                         "stats", 4 << 20};

class LimitedDaemon : public quadcrl::test::Process {
 public:
  // `prefix`: a command that runs the daemon (prlimit ...), or none.
  LimitedDaemon(const DaemonKind& kind, const fs::path& dir, const std::vector<std::string>& options,
                std::vector<std::string> prefix = {})
      : dir_(dir) {
    fs::create_directories(dir_);
    std::vector<std::string> args = std::move(prefix);
    for (const std::string& a : {std::string(QUADCRL_BINARY_DIR) + "/bin/" + kind.name, std::string("--socket"), socket()})
      args.push_back(a);
    for (const std::string& a : kind.state_options(dir_)) args.push_back(a);
    args.insert(args.end(), options.begin(), options.end());
    start(args, dir_ / "daemon.log");
    quadcrl::test::wait_for_socket(socket(), 20);
  }
  std::string socket() const { return (dir_ / "sock").string(); }
  std::string log() const { return file_text(dir_ / "daemon.log"); }

 private:
  fs::path dir_;
};

// A client that sends its request one byte at a time and never finishes it; keeps what the
// daemon tells it and whether it closed the connection.
class Trickler {
 public:
  explicit Trickler(const std::string& socket) {
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    socket.copy(a.sun_path, sizeof a.sun_path - 1);
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (::connect(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0) closed_ = true;
    trickle();
  }
  ~Trickler() { ::close(fd_); }
  Trickler(const Trickler&) = delete;
  Trickler& operator=(const Trickler&) = delete;

  // One more byte of a line that never ends, and what the daemon sent meanwhile.
  void trickle() {
    if (closed_) return;
    const bool sent = ::send(fd_, "{", 1, MSG_NOSIGNAL | MSG_DONTWAIT) == 1 || errno == EAGAIN;
    char chunk[4096];
    for (;;) {  // what the daemon sent before it closed is still there to read
      const ssize_t n = ::recv(fd_, chunk, sizeof chunk, MSG_DONTWAIT);
      if (n <= 0) {
        closed_ = !sent || n == 0 || errno != EAGAIN;
        return;
      }
      received_.append(chunk, static_cast<std::size_t>(n));
    }
  }
  bool closed() const { return closed_; }
  // The error code of the line the daemon sent before closing ("" if none).
  std::string code() const {
    const std::size_t end = received_.find('\n');
    if (end == std::string::npos) return "";
    const json line = json::parse(received_.substr(0, end), nullptr, false);
    return line.is_object() && line.contains("error") ? line["error"].value("code", "") : "";
  }

 private:
  int fd_ = -1;
  bool closed_ = false;
  std::string received_;
};

// Trickles on every open trickler, a byte every 50 ms, until all are closed or `seconds` pass.
void trickle_until_closed(std::vector<std::unique_ptr<Trickler>>& tricklers, double seconds) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
  for (bool open = true; open && Clock::now() < deadline;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    open = false;
    for (auto& t : tricklers) {
      t->trickle();
      open |= !t->closed();
    }
  }
}

// Whether `request` gets "ok": true on a new connection (not busy, not closed unanswered).
bool answered(const std::string& socket, const json& request) {
  const json reply = Connection(socket).request(request);
  return reply.is_object() && reply.value("ok", false);
}

// The same from a process of uid and gid 65534 (nobody).
bool answered_as_nobody(const std::string& socket, const json& request) {
  const pid_t child = ::fork();
  if (child == 0) {
    if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
    ::_exit(answered(socket, request) ? 0 : 1);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

// The CPU time (user + system) a process has used, in seconds.
double cpu_seconds(pid_t pid) {
  const std::string stat = file_text("/proc/" + std::to_string(pid) + "/stat");
  std::istringstream fields(stat.substr(stat.rfind(')') + 2));
  std::string field;
  for (int k = 3; k < 14; ++k) fields >> field;  // state .. cmajflt: fields 3-13
  long utime = 0, stime = 0;
  fields >> utime >> stime;
  return static_cast<double>(utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

class ClientLimits : public testing::TestWithParam<DaemonKind> {
 protected:
  fs::path fresh_dir(const std::string& name) const { return quadcrl::test::fresh_dir("ql_" + GetParam().name + "_" + name); }
};

// Root's 8 tricklers against 6 places and 4 per user: the cap leaves room for nobody, whose
// request is answered without taking anyone's place; root's own request takes the place of
// one of its tricklers (or, on a slow machine, of one the deadline closed); every trickler,
// trickling on, is told busy or timeout and closed.
TEST_P(ClientLimits, TricklersLockOutNeitherAnotherUserNorTheirOwn) {
  const group* nobody_group = ::getgrgid(65534);  // nogroup on Debian, nobody elsewhere
  if (::geteuid() != 0 || !nobody_group) GTEST_SKIP() << "needs root and a group 65534: the daemon switches to another uid";
  const fs::path dir = fresh_dir("trickle");
  LimitedDaemon daemon(
      GetParam(), dir,
      {"--max-clients", "6", "--max-clients-per-uid", "4", "--line-deadline", "1", "--group", nobody_group->gr_name});
  ::chmod(daemon.socket().c_str(), 0666);  // let nobody reach the credentials check
  ::chmod(dir.c_str(), 0755);
  std::vector<std::unique_ptr<Trickler>> tricklers;
  for (int k = 0; k < 8; ++k) tricklers.push_back(std::make_unique<Trickler>(daemon.socket()));
  const json request = {{"v", 1}, {"cmd", GetParam().command}};

  EXPECT_TRUE(answered_as_nobody(daemon.socket(), request)) << daemon.log();
  EXPECT_EQ(daemon.log().find("to make room for a client of uid 65534"), std::string::npos) << daemon.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // past the eviction grace (a quarter of the deadline)
  EXPECT_TRUE(answered(daemon.socket(), request)) << daemon.log();

  trickle_until_closed(tricklers, 10);
  int timeouts = 0;
  for (const auto& t : tricklers) {
    EXPECT_TRUE(t->closed()) << "a trickler is still connected";
    EXPECT_TRUE(t->code() == "busy" || t->code() == "timeout") << "told '" << t->code() << "'";
    timeouts += t->code() == "timeout";
  }
  EXPECT_GE(timeouts, 3);  // root's 4 places: its tricklers' (and wait_for_socket's probe's); its request takes one
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// Under a limit of 32 descriptors, 40 idle clients: those beyond what the daemon can hold
// are told busy, and the daemon then sleeps in poll instead of retrying accept.
TEST_P(ClientLimits, AtTheDescriptorLimitRepliesBusyWithoutSpinning) {
  if (!fs::exists("/usr/bin/prlimit")) GTEST_SKIP() << "no prlimit here";
  const fs::path dir = fresh_dir("nofile");
  LimitedDaemon daemon(GetParam(), dir, {}, {"/usr/bin/prlimit", "--nofile=32", "--"});
  std::vector<std::unique_ptr<Connection>> clients;
  for (int k = 0; k < 40; ++k) clients.push_back(std::make_unique<Connection>(daemon.socket()));
  EXPECT_EQ(clients.back()->reply(3)["error"]["code"], "busy") << daemon.log();
  const double before = cpu_seconds(daemon.pid());
  std::this_thread::sleep_for(std::chrono::seconds(1));
  EXPECT_LT(cpu_seconds(daemon.pid()) - before, 0.1) << "the daemon spins at the descriptor limit";
  clients.clear();
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  fs::remove_all(dir);
}

// A line over the limit that arrives whole, with a request after it, is refused and closes
// the connection: the request after it is not served.
TEST_P(ClientLimits, ALineOverTheLimitClosesTheConnectionEvenWhenItArrivesWhole) {
  const fs::path dir = fresh_dir("long_line");
  LimitedDaemon daemon(GetParam(), dir, {});
  Connection c(daemon.socket());
  const std::string request = json{{"v", 1}, {"cmd", GetParam().command}}.dump() + "\n";
  // Past the limit by less than one read (the daemon reads 16 KiB at a time): the line ends
  // within the read that crosses the limit.
  ASSERT_TRUE(c.send_raw(std::string(GetParam().max_line_bytes + 10'000, ' ') + request + request));
  EXPECT_EQ(quadcrl::test::reply_error_code(c.reply(10)), "line_too_long");
  EXPECT_TRUE(c.closed_within(10)) << "the connection stayed open after a refused line";
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  fs::remove_all(dir);
}

// The limit is the longest line served: a request padded to exactly the limit is answered,
// one byte more is refused.
TEST_P(ClientLimits, ALineOfTheLimitIsServedAndOneByteMoreIsRefused) {
  const fs::path dir = fresh_dir("limit_line");
  LimitedDaemon daemon(GetParam(), dir, {});
  const std::string request = json{{"v", 1}, {"cmd", GetParam().command}}.dump();
  const auto padded_to = [&](std::size_t bytes) { return std::string(bytes - request.size(), ' ') + request + "\n"; };
  {
    Connection c(daemon.socket());
    ASSERT_TRUE(c.send_raw(padded_to(GetParam().max_line_bytes)));
    EXPECT_EQ(c.reply(10).value("ok", false), true) << "a line of the limit was not served";
  }
  Connection c(daemon.socket());
  ASSERT_TRUE(c.send_raw(padded_to(GetParam().max_line_bytes + 1)));
  EXPECT_EQ(quadcrl::test::reply_error_code(c.reply(10)), "line_too_long");
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  fs::remove_all(dir);
}

// A client that sends requests and never reads their replies is closed once 4 MiB of them
// wait, not kept open with its replies thrown away.
TEST_P(ClientLimits, AClientThatNeverReadsIsClosedAtTheOutputLimit) {
  const fs::path dir = fresh_dir("never_reads");
  LimitedDaemon daemon(GetParam(), dir, {});
  Connection c(daemon.socket());
  const std::string requests = [&] {
    std::string batch;
    for (int k = 0; k < 1000; ++k) batch += json{{"v", 1}, {"cmd", GetParam().command}}.dump() + "\n";
    return batch;
  }();
  for (int k = 0; k < 400 && daemon.log().find("dropped a client that reads too slowly") == std::string::npos; ++k)
    if (!c.send_raw(requests)) break;  // closed meanwhile
  ASSERT_NE(daemon.log().find("dropped a client that reads too slowly"), std::string::npos) << daemon.log();
  EXPECT_TRUE(c.hung_up_within(10)) << "a dropped client stayed connected";
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(BothDaemons, ClientLimits, testing::Values(kQuadcrld, kSoiamd),
                         [](const testing::TestParamInfo<DaemonKind>& info) { return info.param.name; });

}  // namespace
