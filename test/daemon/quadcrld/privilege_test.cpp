// quadcrld's privilege model (docs/service.md, "Security"), with a root daemon and a client of its
// --group that is nobody: the client's plugin runs as the client, the errors about a path do
// not tell a file the client may not read from a missing one (a checkpoint to resume, a warm
// start's demonstrations, which the job then reads as the client), shutting down and other users'
// jobs need an admin, and a client-named file is never read whole in the event loop.
#include <fcntl.h>
#include <grp.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test/daemon/daemons.hpp"
#include "test/daemon/process_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using quadcrl::test::as_nobody;
using quadcrl::test::Connection;
using quadcrl::test::file_text;
using quadcrl::test::job_record;
using quadcrl::test::reply_error_code;
using quadcrl::test::reply_error_message;

constexpr gid_t kUsers = 100;  // the admin group of these tests ("users")

const std::string kQuadcrld = std::string(QUADCRL_BINARY_DIR) + "/bin/quadcrld";
const fs::path kRecordsEuid = fs::path(QUADCRL_BINARY_DIR) / "test" / "libquadcrl_test_plugin_records_euid.so";

// A root quadcrld whose --group is nogroup (nobody's), its socket open for nobody to reach.
class RootDaemon : public quadcrl::test::Process {
 public:
  RootDaemon(const fs::path& dir, std::vector<std::string> options = {}) : dir_(dir) {
    fs::create_directories(dir_);
    fs::permissions(dir_, fs::perms(0755));
    std::vector<std::string> args = {kQuadcrld,       "--socket", socket(),  "--state-dir", (dir_ / "state").string(),
                                     "--max-workers", "2",        "--group", "nogroup"};
    args.insert(args.end(), options.begin(), options.end());
    start(args, dir_ / "daemon.log");
    quadcrl::test::wait_for_socket(socket(), 20);
    ::chmod(socket().c_str(), 0666);
  }
  std::string socket() const { return (dir_ / "sock").string(); }
  std::string log() const { return file_text(dir_ / "daemon.log"); }

 private:
  fs::path dir_;
};

json serial_cartpole(std::int64_t max_steps) {
  return {{"task", "cartpole"}, {"mode", "serial"}, {"policy", "mlp"}, {"batch_steps", 1000}, {"max_steps", max_steps}};
}

// One request as nobody (with `groups`); its reply.
json request_as_nobody(const std::string& socket, const json& request, const std::vector<gid_t>& groups = {}) {
  const std::string reply = as_nobody(groups, [&] { return Connection(socket).request(request).dump(); });
  return json::parse(reply, nullptr, false);
}

json resume_from(const fs::path& checkpoint) {
  json spec = serial_cartpole(1000);
  spec["resume"] = checkpoint.string();
  return {{"cmd", "submit"}, {"spec", spec}};
}

json watch_to_end(const std::string& socket, const std::string& job) {
  Connection c(socket);
  json event = c.request({{"cmd", "watch"}, {"job", job}});
  while (!event.is_null() && event.value("event", "") != "end") event = c.reply(60);
  return event;
}

class QuadcrldPrivilege : public testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root: the daemon it starts runs as another user";
    dir_ = quadcrl::test::fresh_dir("qd_privilege");
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(QuadcrldPrivilege, AClientsPluginRunsAsTheClient) {
  fs::create_directories(dir_ / "out");
  fs::permissions(dir_ / "out", fs::perms::all);
  fs::copy_file(kRecordsEuid, dir_ / "librecords_euid.so");
  fs::permissions(dir_ / "librecords_euid.so", fs::perms(0644));
  ::setenv("QUADCRL_TEST_EUID_FILE", (dir_ / "out" / "euid").c_str(), 1);  // the daemon and its jobs inherit it
  RootDaemon daemon(dir_);
  ::unsetenv("QUADCRL_TEST_EUID_FILE");
  json spec = serial_cartpole(1000);
  spec["task"] = "plugin:" + (dir_ / "librecords_euid.so").string();
  const json submitted = request_as_nobody(daemon.socket(), {{"cmd", "submit"}, {"spec", spec}});
  ASSERT_TRUE(submitted.value("ok", false)) << submitted.dump();
  const json end = watch_to_end(daemon.socket(), submitted["job"]);
  EXPECT_EQ(end.value("state", ""), "failed") << end.dump();
  EXPECT_NE(end.value("error", "").find("quadcrl_create_env"), std::string::npos) << end.dump() << daemon.log();
  EXPECT_EQ(file_text(dir_ / "out" / "euid"), "65534\n") << "the plugin's constructor ran as another user than the client";
  EXPECT_EQ(daemon.stop(), 0);
}

// A job's folder is its owner's (its code runs there with it as its working directory), but
// not its record: whom the job runs as is the daemon's to say. A record the owner's code
// plants in the folder is not read, and the real one cannot be reached from there.
TEST_F(QuadcrldPrivilege, ARecordTheJobsOwnerPlantsIsNotRead) {
  std::string job;
  {
    RootDaemon daemon(dir_);
    const json submitted = request_as_nobody(daemon.socket(), {{"cmd", "submit"}, {"spec", serial_cartpole(1000)}});
    ASSERT_TRUE(submitted.value("ok", false)) << submitted.dump();
    job = submitted["job"];
    ASSERT_EQ(watch_to_end(daemon.socket(), job).value("state", ""), "done") << daemon.log();
    EXPECT_EQ(daemon.stop(), 0);
  }
  json forged = job_record(dir_ / "state", job);
  forged["state"] = "queued";
  forged["owner"] = {{"uid", 0}, {"gid", 0}, {"groups", json::array()}};
  const int folder = ::open((dir_ / "state" / "jobs" / job).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  ASSERT_GE(folder, 0);
  const std::string planted = as_nobody({}, [&] {
    if (::fchdir(folder) != 0) return std::string("cannot enter the job folder");
    std::ofstream("record.json") << forged.dump();  // where the record would be, were it the folder's
    const int real = ::open(("../../records/" + job + ".json").c_str(), O_WRONLY | O_CLOEXEC);
    return std::string(real >= 0 ? "the real record is writable" : "planted");
  });
  ::close(folder);
  EXPECT_EQ(planted, "planted");
  RootDaemon again(dir_);
  const json status = Connection(again.socket()).request({{"cmd", "status"}, {"job", job}})["job"];
  EXPECT_EQ(status.value("state", ""), "done") << status.dump() << again.log();
  EXPECT_EQ(status.value("starts", 0), 1) << "the job ran again, as root";
  EXPECT_EQ(again.stop(), 0);
}

// A client in more supplementary groups than the daemon's first guess (256) is still known:
// its request is answered, not failed as internal.
TEST_F(QuadcrldPrivilege, AClientInManyGroupsIsServed) {
  RootDaemon daemon(dir_);
  std::vector<gid_t> groups;
  for (gid_t g = 2000; g < 2300; ++g) groups.push_back(g);
  const json reply = request_as_nobody(daemon.socket(), {{"cmd", "cancel"}, {"job", "job-99"}}, groups);
  EXPECT_EQ(reply_error_code(reply), "not_found") << reply.dump();
  EXPECT_EQ(daemon.stop(), 0);
}

// --group's members may connect whether it is their primary group or one of their others (a
// user added with usermod -aG); others may not.
TEST_F(QuadcrldPrivilege, AMemberOfTheGroupBySupplementaryGroupIsServed) {
  quadcrl::test::Process daemon;
  const std::string socket = (dir_ / "sock").string();
  fs::create_directories(dir_);
  fs::permissions(dir_, fs::perms(0755));
  daemon.start({kQuadcrld, "--socket", socket, "--state-dir", (dir_ / "state").string(), "--group", "users"},
               dir_ / "daemon.log");
  ASSERT_TRUE(quadcrl::test::wait_for_socket(socket, 20)) << file_text(dir_ / "daemon.log");
  ::chmod(socket.c_str(), 0666);  // the file lets anyone reach the daemon: its peer check decides
  const json member = request_as_nobody(socket, {{"cmd", "list"}}, {kUsers});
  EXPECT_TRUE(member.value("ok", false)) << member.dump();
  // Refused at once, before any request (which would meet a closed connection).
  const json other = json::parse(as_nobody({}, [&] { return Connection(socket).reply(10).dump(); }), nullptr, false);
  EXPECT_EQ(reply_error_code(other), "forbidden") << other.dump();
  EXPECT_EQ(daemon.stop(), 0);
}

TEST_F(QuadcrldPrivilege, AFileTheClientMayNotReadLooksMissing) {
  RootDaemon daemon(dir_);
  const fs::path secret = dir_ / "secret.qcrl", missing = dir_ / "missing.qcrl";
  std::ofstream(secret) << "root's, not a checkpoint";
  fs::permissions(secret, fs::perms(0600));
  const json unreadable = request_as_nobody(daemon.socket(), resume_from(secret));
  const json absent = request_as_nobody(daemon.socket(), resume_from(missing));
  EXPECT_EQ(reply_error_code(unreadable), "bad_field") << unreadable.dump();
  std::string told = reply_error_message(unreadable);
  ASSERT_NE(told.find(secret.string()), std::string::npos) << told;
  told.replace(told.find(secret.string()), secret.string().size(), missing.string());
  EXPECT_EQ(told, reply_error_message(absent)) << absent.dump();
  EXPECT_NE(told.find("cannot read"), std::string::npos) << told;
  EXPECT_EQ(daemon.stop(), 0);
}

json warm_start_from(const fs::path& demonstrations, const std::string& task = "hover") {
  json spec = {{"task", task},        {"mode", "serial"},   {"policy", "mlp"},
               {"policy_hidden", 16}, {"policy_trunk", 16}, {"batch_steps", 800},
               {"envs", 1},           {"max_steps", 800},   {"warm_start", demonstrations.string()}};
  return {{"cmd", "submit"}, {"spec", spec}};
}

// Two XY episodes of a steady command (what the job clones, as the client).
void write_demonstration(const fs::path& path) {
  std::ofstream csv(path);
  csv << "episode,plane,time_s,ex_m,ey_m,ez_m,roll,pitch,yaw_rate,vertical_speed\n";
  for (int e = 0; e < 2; ++e)
    for (int k = 0; k < 20; ++k) csv << e << ",xy," << 0.05 * k << "," << 0.5 - 0.01 * k << ",0,0,0,0.1,0,0\n";
}

TEST_F(QuadcrldPrivilege, AWarmStartFileTheClientMayNotReadLooksMissing) {
  RootDaemon daemon(dir_);
  const fs::path secret = dir_ / "secret.csv", missing = dir_ / "missing.csv";
  write_demonstration(secret);
  fs::permissions(secret, fs::perms(0600));
  const json unreadable = request_as_nobody(daemon.socket(), warm_start_from(secret));
  const json absent = request_as_nobody(daemon.socket(), warm_start_from(missing));
  EXPECT_EQ(reply_error_code(unreadable), "bad_field") << unreadable.dump();
  std::string told = reply_error_message(unreadable);
  ASSERT_NE(told.find(secret.string()), std::string::npos) << told;
  told.replace(told.find(secret.string()), secret.string().size(), missing.string());
  EXPECT_EQ(told, reply_error_message(absent)) << absent.dump();
  EXPECT_TRUE(told.starts_with("spec.warm_start: cannot read ")) << told;
  EXPECT_EQ(daemon.stop(), 0);
}

TEST_F(QuadcrldPrivilege, AWarmStartOfAnotherFormatOrTaskIsRefusedAtSubmit) {
  RootDaemon daemon(dir_);
  const fs::path notes = dir_ / "notes.csv", demo = dir_ / "demo.csv";
  std::ofstream(notes) << "x,y\n1,2\n";
  write_demonstration(demo);
  fs::permissions(notes, fs::perms(0644));
  fs::permissions(demo, fs::perms(0644));
  const json other_format = request_as_nobody(daemon.socket(), warm_start_from(notes));
  EXPECT_EQ(reply_error_code(other_format), "bad_field") << other_format.dump();
  EXPECT_NE(
      reply_error_message(other_format).find("spec.warm_start: demonstrations " + notes.string() + ": neither a SOIAM memory"),
      std::string::npos)
      << other_format.dump();
  const json other_task = request_as_nobody(daemon.socket(), warm_start_from(demo, "cartpole"));
  EXPECT_EQ(reply_error_message(other_task),
            "spec.warm_start: demonstrations " + demo.string() + ": demonstrations are of the hover task, not 'cartpole'")
      << other_task.dump();
  EXPECT_EQ(daemon.stop(), 0);
}

TEST_F(QuadcrldPrivilege, AWarmStartJobReadsItsDemonstrationsAsTheClient) {
  RootDaemon daemon(dir_);
  const fs::path demo = dir_ / "demo.csv";
  write_demonstration(demo);
  fs::permissions(demo, fs::perms(0644));
  const json submitted = request_as_nobody(daemon.socket(), warm_start_from(demo));
  ASSERT_TRUE(submitted.value("ok", false)) << submitted.dump();
  const json end = watch_to_end(daemon.socket(), submitted["job"]);
  EXPECT_EQ(end.value("state", ""), "done") << end.dump() << daemon.log();
  const std::string log = file_text(dir_ / "state" / "jobs" / submitted["job"].get<std::string>() / "log");
  EXPECT_NE(log.find("warm start: 2 demonstration episodes, 40 samples"), std::string::npos) << log;
  EXPECT_EQ(daemon.stop(), 0);
}

TEST_F(QuadcrldPrivilege, ShutdownAndOtherUsersJobsNeedAnAdmin) {
  RootDaemon daemon(dir_, {"--admin-group", "users"});
  Connection root(daemon.socket());
  const json submitted = root.request({{"cmd", "submit"}, {"spec", serial_cartpole(100'000'000)}});
  ASSERT_TRUE(submitted.value("ok", false)) << submitted.dump();
  const std::string job = submitted["job"];
  for (const std::string command : {"cancel", "checkpoint"}) {
    const json refused = request_as_nobody(daemon.socket(), {{"cmd", command}, {"job", job}});
    EXPECT_EQ(reply_error_code(refused), "forbidden") << command << ": " << refused.dump();
  }
  const json not_stopped = request_as_nobody(daemon.socket(), {{"cmd", "shutdown"}});
  EXPECT_EQ(reply_error_code(not_stopped), "forbidden") << not_stopped.dump();
  EXPECT_TRUE(root.request({{"cmd", "list"}}).value("ok", false)) << "the daemon stopped for a client that is no admin";
  const json cancelled = request_as_nobody(daemon.socket(), {{"cmd", "cancel"}, {"job", job}}, {kUsers});
  EXPECT_TRUE(cancelled.value("ok", false)) << cancelled.dump();
  EXPECT_EQ(watch_to_end(daemon.socket(), job).value("state", ""), "cancelled");
  const json stopped = request_as_nobody(daemon.socket(), {{"cmd", "shutdown"}}, {kUsers});
  EXPECT_TRUE(stopped.value("stopping", false)) << stopped.dump();
  const int status = daemon.wait();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << daemon.log();
}

// A gigabyte named for resume is refused from its first bytes: the daemon's memory stays
// small (reading it whole took 2 GB and 7.5 s of its event loop) and it serves on.
TEST_F(QuadcrldPrivilege, AHugeResumeFileIsRefusedFromItsHeader) {
  RootDaemon daemon(dir_);
  const fs::path huge = dir_ / "huge.qcrl";
  {
    const int fd = ::open(huge.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
    ASSERT_EQ(::ftruncate(fd, (off_t{1} << 30) - 1), 0);  // sparse: no disk, all zeros
    ::close(fd);
  }
  const json refused = request_as_nobody(daemon.socket(), resume_from(huge));
  EXPECT_NE(reply_error_message(refused).find("bad magic"), std::string::npos) << refused.dump();
  EXPECT_TRUE(Connection(daemon.socket()).request({{"cmd", "list"}}).value("ok", false));
  // A quarter of the file: ASan's shadow memory alone puts the daemon at ≈ 66 MiB.
  EXPECT_LT(quadcrl::test::peak_rss_kib(daemon.pid()), 256 * 1024) << "the daemon read the file";
  EXPECT_EQ(daemon.stop(), 0);
}

// A daemon that is not root (nobody here) cannot run another user's plugin as them: it takes
// it only from --plugin-dir, never from anywhere the client names, nor through a link the
// client re-points after the submit.
TEST_F(QuadcrldPrivilege, ADaemonThatIsNotRootRunsOtherUsersPluginsOnlyFromItsPluginDir) {
  fs::create_directories(dir_ / "plugins");
  fs::copy_file(kRecordsEuid, dir_ / "plugins" / "librecords_euid.so");
  fs::copy_file(kRecordsEuid, dir_ / "librecords_euid.so");
  for (const fs::path& p : {dir_ / "plugins" / "librecords_euid.so", dir_ / "librecords_euid.so"})
    fs::permissions(p, fs::perms(0644));
  ASSERT_EQ(::chown(dir_.c_str(), 65534, 65534), 0);  // the daemon's socket and state go there
  // nobody runs a copy: the build tree may lie under a folder only its owner can enter.
  const fs::path program = dir_ / "quadcrld";
  fs::copy_file(kQuadcrld, program);
  const std::string socket = (dir_ / "sock").string();
  const pid_t daemon = ::fork();
  if (daemon == 0) {
    std::freopen((dir_ / "daemon.log").c_str(), "a", stderr);
    if (::setgroups(0, nullptr) != 0 || ::setresgid(65534, 65534, 65534) != 0 || ::setresuid(65534, 65534, 65534) != 0)
      ::_exit(126);
    ::execl(program.c_str(), program.c_str(), "--socket", socket.c_str(), "--state-dir", (dir_ / "state").c_str(), "--group",
            "nogroup", "--plugin-dir", (dir_ / "plugins").c_str(), nullptr);
    ::_exit(127);
  }
  ASSERT_TRUE(quadcrl::test::wait_for_socket(socket, 20)) << file_text(dir_ / "daemon.log");
  const auto submit_plugin = [&](const fs::path& library) {
    json spec = serial_cartpole(1000);
    spec["task"] = "plugin:" + library.string();
    // Another user than the daemon's, of its --group.
    return json::parse(quadcrl::test::as_user(65533, {},
                                              [&] {
                                                return Connection(socket).request({{"cmd", "submit"}, {"spec", spec}}).dump();
                                              }),
                       nullptr, false);
  };
  const json elsewhere = submit_plugin(dir_ / "librecords_euid.so");
  EXPECT_EQ(reply_error_code(elsewhere), "forbidden") << elsewhere.dump();
  EXPECT_NE(reply_error_message(elsewhere).find("--plugin-dir"), std::string::npos) << elsewhere.dump();
  const json vetted = submit_plugin(dir_ / "plugins" / "librecords_euid.so");
  EXPECT_TRUE(vetted.value("ok", false)) << vetted.dump() << file_text(dir_ / "daemon.log");
  // Through a link the client owns: the job records the library vetted, so re-pointing the
  // link afterwards changes nothing of what it loads.
  const fs::path link = dir_ / "link.so";
  fs::create_symlink(dir_ / "plugins" / "librecords_euid.so", link);
  const json linked = submit_plugin(link);
  ASSERT_TRUE(linked.value("ok", false)) << linked.dump();
  fs::remove(link);
  fs::create_symlink(dir_ / "librecords_euid.so", link);
  EXPECT_EQ(job_record(dir_ / "state", linked["job"])["spec"]["task"],
            "plugin:" + fs::canonical(dir_ / "plugins" / "librecords_euid.so").string());
  ::kill(daemon, SIGTERM);
  int status = 0;
  ::waitpid(daemon, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << file_text(dir_ / "daemon.log");
}

}  // namespace
