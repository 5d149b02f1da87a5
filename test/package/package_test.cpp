// The Debian package on this machine, end to end: scripts/package builds it, dpkg installs
// it (files, the quadcrl user, the state directory, the sockets enabled, units that
// systemd-analyze accepts), the installed programs run a short job as quadcrl with the source
// and build trees hidden, then dpkg removes and purges it and nothing of it is left but the
// expired account. It changes the real system, so it runs only as root with dpkg, on a machine
// without quadcrl installed nor a quadcrl user, and purges the package and deletes the user
// even when it fails. Label "package" (.ci/run); scripts/test leaves it out.
#include <pwd.h>
#include <shadow.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/daemon/process_helpers.hpp"
#include "test/package/shell.hpp"

namespace {

namespace fs = std::filesystem;
using quadcrl::test::fresh_dir;

using quadcrl::test::CommandResult;
CommandResult run(const std::string& command) { return quadcrl::test::run_command(command); }

bool package_known_to_dpkg() { return run("dpkg-query -W -f='${Status}' quadcrl").status == 0; }

// Leaves the machine as the test found it: no package (purged), no quadcrl user or group.
class SystemRestorer {
 public:
  SystemRestorer() = default;
  SystemRestorer(const SystemRestorer&) = delete;
  SystemRestorer& operator=(const SystemRestorer&) = delete;
  ~SystemRestorer() {
    if (package_known_to_dpkg()) run("dpkg --purge quadcrl");
    if (::getpwnam("quadcrl")) run("userdel quadcrl");
    run("getent group quadcrl && groupdel quadcrl");
  }
};

// The Debian package's path, from scripts/package's last line "package: PATH".
std::string built_package(const std::string& output) {
  std::smatch m;
  const std::regex line(R"(package: (\S+\.deb)\n?$)");
  return std::regex_search(output, m, line) ? m[1].str() : "";
}

const std::vector<std::string> kInstalledFiles = {
    "/usr/bin/quadcrl",
    "/usr/bin/quadcrld",
    "/usr/bin/soiamd",
    "/usr/lib/systemd/system/quadcrld.service",
    "/usr/lib/systemd/system/quadcrld.socket",
    "/usr/lib/systemd/system/soiamd.service",
    "/usr/lib/systemd/system/soiamd.socket",
    "/usr/lib/sysusers.d/quadcrl.conf",
    "/usr/lib/tmpfiles.d/quadcrl.conf",
    "/etc/quadcrl/quadcrld.conf",
    "/etc/quadcrl/soiamd.conf",
    "/usr/share/quadcrl/mujoco/inverted_pendulum.xml",
    "/usr/share/quadcrl/mujoco/reacher.xml",
    "/usr/share/doc/quadcrl/docs/protocol.md",
    "/usr/share/doc/quadcrl/README.md",
    "/usr/share/doc/quadcrl/copyright",
    "/usr/share/man/man1/quadcrl.1.gz",
    "/usr/share/man/man1/quadcrld.1.gz",
    "/usr/share/man/man1/soiamd.1.gz",
};
const std::vector<std::string> kEnabledSockets = {"/etc/systemd/system/sockets.target.wants/quadcrld.socket",
                                                  "/etc/systemd/system/sockets.target.wants/soiamd.socket"};

void expect_installed_files() {
  for (const auto& f : kInstalledFiles) EXPECT_TRUE(fs::exists(f)) << f << " is not installed";
  for (const auto& s : kEnabledSockets) EXPECT_TRUE(fs::is_symlink(s)) << s << ": the socket is not enabled";
  EXPECT_EQ(run("dpkg-query --control-show quadcrl conffiles").output, "/etc/quadcrl/quadcrld.conf\n/etc/quadcrl/soiamd.conf\n");
  for (const std::string program : {"quadcrl", "quadcrld", "soiamd"}) {
    const CommandResult version = run("/usr/bin/" + program + " --version");
    EXPECT_EQ(version.status, 0);
    EXPECT_TRUE(quadcrl::test::is_version_line(program, version.output)) << version.output;
    EXPECT_EQ(quadcrl::test::file_text("/usr/bin/" + program).find(QUADCRL_SOURCE_DIR), std::string::npos)
        << "/usr/bin/" << program << " names the source tree " << QUADCRL_SOURCE_DIR;
  }
}

void expect_quadcrl_user() {
  const passwd* user = ::getpwnam("quadcrl");
  ASSERT_NE(user, nullptr) << "no quadcrl user after dpkg -i";
  EXPECT_LT(user->pw_uid, 1000u) << "quadcrl is not a system user";
  EXPECT_STREQ(user->pw_dir, "/var/lib/quadcrl");
  EXPECT_STREQ(user->pw_shell, "/usr/sbin/nologin");
  struct stat st {};
  ASSERT_EQ(::stat("/var/lib/quadcrl", &st), 0) << "no state directory /var/lib/quadcrl";
  EXPECT_EQ(st.st_uid, user->pw_uid);
  EXPECT_EQ(st.st_mode & 07777, 0750u);
}

void expect_units_verify() {
  const std::string units = "/usr/lib/systemd/system/";
  const CommandResult verify = run("systemd-analyze verify " + units + "quadcrld.service " + units + "quadcrld.socket " + units +
                                   "soiamd.service " + units + "soiamd.socket");
  EXPECT_EQ(verify.status, 0) << verify.output;
}

// installed_job.sh, copied out of the trees it runs without; stopped after 5 minutes at most.
void expect_installed_job_runs(const fs::path& work) {
  fs::create_directories(work);
  fs::copy_file(fs::path(QUADCRL_SOURCE_DIR) / "test/package/installed_job.sh", work / "installed_job.sh");
  const CommandResult job = run("timeout 300 " + quadcrl::test::with_source_and_build_trees_hidden(
                                                     "sh " + (work / "installed_job.sh").string() + " " + work.string()));
  EXPECT_EQ(job.status, 0) << job.output;
  EXPECT_NE(job.output.find("job-1 done"), std::string::npos) << job.output;
  EXPECT_NE(job.output.find("job-2 done"), std::string::npos) << job.output;
}

// What a purge must leave: nothing of the package but the quadcrl account, expired.
void expect_purged() {
  EXPECT_FALSE(package_known_to_dpkg());
  for (const char* gone : {"/etc/quadcrl", "/var/lib/quadcrl"}) EXPECT_FALSE(fs::exists(gone)) << gone;
  const CommandResult left = run("find /etc /usr /var/lib -xdev \\( -name '*quadcrl*' -o -name '*soiamd*' \\) -print");
  EXPECT_EQ(left.output, "") << "left after the purge";
  const spwd* shadow = ::getspnam("quadcrl");
  ASSERT_NE(shadow, nullptr) << "the purge deleted the quadcrl account";
  EXPECT_EQ(shadow->sp_expire, 1) << "the purge left the quadcrl account valid";
}

TEST(Package, InstallsAServiceThatRunsAJobAndPurgesCleanly) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root: it installs the package into this machine with dpkg";
  if (!fs::exists("/usr/bin/dpkg")) GTEST_SKIP() << "needs dpkg (a Debian machine)";
  if (package_known_to_dpkg()) GTEST_SKIP() << "quadcrl is installed here (dpkg -l quadcrl): the test would replace it";
  if (::getpwnam("quadcrl"))
    GTEST_SKIP() << "a quadcrl user exists here (scripts/install-service?): the test creates and deletes its own";
  SystemRestorer restorer;
  const fs::path work = fresh_dir("package_test");

  const CommandResult package = run(std::string(QUADCRL_SOURCE_DIR) + "/scripts/package --build-dir " + QUADCRL_BINARY_DIR);
  ASSERT_EQ(package.status, 0) << package.output;
  const std::string deb = built_package(package.output);
  ASSERT_FALSE(deb.empty()) << "scripts/package named no .deb: " << package.output;

  const CommandResult install = run("dpkg --install " + deb);
  ASSERT_EQ(install.status, 0) << install.output;
  expect_installed_files();
  expect_quadcrl_user();
  expect_units_verify();
  expect_installed_job_runs(work);

  const CommandResult removal = run("dpkg --remove quadcrl");
  ASSERT_EQ(removal.status, 0) << removal.output;
  EXPECT_FALSE(fs::exists("/usr/bin/quadcrld"));
  for (const char* conffile : {"/etc/quadcrl/quadcrld.conf", "/etc/quadcrl/soiamd.conf"})
    EXPECT_TRUE(fs::exists(conffile)) << "dpkg -r removed the conffile " << conffile;
  EXPECT_TRUE(fs::exists("/var/lib/quadcrl")) << "dpkg -r removed the daemons' state";

  const CommandResult purge = run("dpkg --purge quadcrl");
  ASSERT_EQ(purge.status, 0) << purge.output;
  expect_purged();
  fs::remove_all(work);
}

}  // namespace
