// soiamd's side of the privilege model (docs/service.md, "Security"), with a root soiamd and a client
// of its --group that is nobody: `load` opens the file as the client, so a file the client
// may not read looks missing; a huge file is refused from its first bytes without the daemon
// reading it; and only an admin may shut it down.
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test/daemon/process_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using quadcrl::test::as_nobody;
using quadcrl::test::Connection;
using quadcrl::test::file_text;
using quadcrl::test::reply_error_code;
using quadcrl::test::reply_error_message;

const std::string kSoiamd = std::string(QUADCRL_BINARY_DIR) + "/bin/soiamd";

class SoiamdPrivilege : public testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root: the daemon it starts runs as another user";
    dir_ = quadcrl::test::fresh_dir("qs_privilege");
    fs::create_directories(dir_);
    fs::permissions(dir_, fs::perms(0755));
    daemon_.start({kSoiamd, "--socket", socket(), "--memory", (dir_ / "memory.soim").string(), "--save-every", "0", "--group",
                   "nogroup", "--admin-group", "users"},
                  dir_ / "soiamd.log");
    quadcrl::test::wait_for_socket(socket(), 10);
    ::chmod(socket().c_str(), 0666);
  }
  void TearDown() override {
    if (daemon_.pid() > 0) {
      EXPECT_EQ(daemon_.stop(), 0) << file_text(dir_ / "soiamd.log");
    }
    fs::remove_all(dir_);
  }
  std::string socket() const { return (dir_ / "sock").string(); }
  json load_as_nobody(const fs::path& path) {
    const std::string reply = as_nobody({}, [&] {
      return Connection(socket()).request({{"cmd", "load"}, {"path", path.string()}}).dump();
    });
    return json::parse(reply, nullptr, false);
  }

  fs::path dir_;
  quadcrl::test::Process daemon_;
};

TEST_F(SoiamdPrivilege, AFileTheClientMayNotReadLooksMissing) {
  const fs::path secret = dir_ / "secret.soim", missing = dir_ / "missing.soim";
  std::ofstream(secret) << "root's, not a memory file";
  fs::permissions(secret, fs::perms(0600));
  const json unreadable = load_as_nobody(secret), absent = load_as_nobody(missing);
  EXPECT_EQ(reply_error_code(unreadable), "bad_memory_file") << unreadable.dump();
  std::string told = reply_error_message(unreadable);
  ASSERT_NE(told.find(secret.string()), std::string::npos) << told;
  told.replace(told.find(secret.string()), secret.string().size(), missing.string());
  EXPECT_EQ(told, reply_error_message(absent)) << absent.dump();
  EXPECT_NE(told.find("cannot read"), std::string::npos) << told;
}

TEST_F(SoiamdPrivilege, AHugeFileIsRefusedFromItsHeader) {
  const fs::path huge = dir_ / "huge.soim";
  {
    const int fd = ::open(huge.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
    ASSERT_EQ(::ftruncate(fd, (off_t{1} << 30) - 1), 0);  // sparse: no disk, all zeros
    ::close(fd);
  }
  const json refused = load_as_nobody(huge);
  EXPECT_NE(reply_error_message(refused).find("bad magic"), std::string::npos) << refused.dump();
  EXPECT_TRUE(Connection(socket()).request({{"cmd", "stats"}}).value("ok", false));
  EXPECT_LT(quadcrl::test::peak_rss_kib(daemon_.pid()), 64 * 1024) << "the daemon read the file";
}

TEST_F(SoiamdPrivilege, ShutdownNeedsAnAdmin) {
  const auto shutdown_as_nobody = [&](const std::vector<gid_t>& groups) {
    return json::parse(as_nobody(groups,
                                 [&] {
                                   return Connection(socket()).request({{"cmd", "shutdown"}}).dump();
                                 }),
                       nullptr, false);
  };
  const json refused = shutdown_as_nobody({});
  EXPECT_EQ(reply_error_code(refused), "forbidden") << refused.dump();
  EXPECT_TRUE(Connection(socket()).request({{"cmd", "stats"}}).value("ok", false))
      << "soiamd stopped for a client that is no admin";
  const json stopped = shutdown_as_nobody({100});  // "users", the --admin-group
  EXPECT_TRUE(stopped.value("stopping", false)) << stopped.dump();
  const int status = daemon_.wait();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << file_text(dir_ / "soiamd.log");
}

}  // namespace
