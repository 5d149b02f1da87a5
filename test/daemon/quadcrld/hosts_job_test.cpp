// quadcrld's jobs on several hosts (daemon/quadcrld/job_process.hpp): the real daemon starts a
// job whose spec names two hosts — both this machine, over TCP on loopback — through mpirun,
// and it is watched, checkpointed on request, stopped with the daemon and resumed at its next
// start, and cancelled, leaving no rank behind; a rank killed at a crash point fails the run
// with mpirun's reason, and the job restarts from its checkpoint within its budget.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "policy/checkpoint.hpp"
#include "test/daemon/daemons.hpp"
#include "test/daemon/process_helpers.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using quadcrl::test::Connection;
using quadcrl::test::file_text;
using quadcrl::test::job_record;
using quadcrl::test::job_status;
using quadcrl::test::submit;
using quadcrl::test::wait_for_updates;
using quadcrl::test::watch_to_end;

// The daemon runs mpirun with this machine's options: more ranks than cores, TCP, as root if we are.
quadcrl::test::Quadcrld daemon_with_mpirun(const fs::path& dir) {
  std::string options = "--oversubscribe --mca btl self,tcp";
  if (::geteuid() == 0) options += " --allow-run-as-root";
  return quadcrl::test::Quadcrld(dir, {"--mpirun", QUADCRL_MPIEXEC, "--mpirun-options", options});
}

// A cartpole job on two ranks of one worker each, both on this machine.
json two_rank_job(const std::string& mode, std::int64_t max_steps) {
  return {{"task", "cartpole"},      {"mode", mode},        {"hosts", {"localhost:1", "localhost:1"}},
          {"policy", "mlp"},         {"batch_steps", 2000}, {"max_steps", max_steps},
          {"checkpoint_every", 1000}};
}

// The processes whose command line names `needle` (the ranks of a job name its folder).
std::vector<pid_t> processes_naming(const std::string& needle) {
  std::vector<pid_t> out;
  for (const auto& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename();
    if (name.find_first_not_of("0123456789") != std::string::npos || std::stoi(name) == ::getpid()) continue;
    std::string command = file_text(entry.path() / "cmdline");
    std::replace(command.begin(), command.end(), '\0', ' ');
    if (command.find(needle) != std::string::npos) out.push_back(std::stoi(name));
  }
  return out;
}

bool none_within(const std::string& needle, double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!processes_naming(needle).empty()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return true;
}

std::int64_t checkpoint_updates(const fs::path& file) {
  return fs::exists(file) ? quadcrl::policy::load_checkpoint(file).counters.updates : -1;
}

TEST(DaemonOnHosts, RunsATwoRankJobThatCheckpointsStopsResumesAndCancels) {
  const fs::path dir = quadcrl::test::fresh_dir("qd_hosts");
  quadcrl::test::Quadcrld daemon = daemon_with_mpirun(dir);
  std::string job;
  {
    Connection c(daemon.socket());
    job = submit(c, two_rank_job("sync", 100'000'000));
  }
  const fs::path folder = daemon.job_dir(job), checkpoint = folder / "checkpoint.qcrl";
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 2)) << file_text(folder / "log");
  EXPECT_NE(file_text(folder / "log").find("1 workers on each of 2 ranks"), std::string::npos) << file_text(folder / "log");

  // A checkpoint on request: SIGUSR1 through mpirun to the ranks (checkpoint_every is 1000).
  ASSERT_FALSE(fs::exists(checkpoint));
  {
    Connection c(daemon.socket());
    EXPECT_TRUE(c.request({{"cmd", "checkpoint"}, {"job", job}}).value("ok", false));
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(checkpoint) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const std::int64_t requested = checkpoint_updates(checkpoint);
  ASSERT_GT(requested, 0) << file_text(folder / "log");

  // The daemon stops: a final checkpoint (SIGUSR2 through mpirun), the job is queued again.
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, static_cast<int>(requested) + 2));
  const std::int64_t before_stop = job_status(daemon.socket(), job)["updates"];
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  EXPECT_TRUE(none_within(folder.string(), 30)) << "a rank outlived its stopped job";
  EXPECT_EQ(job_record(dir / "state", job)["state"], "queued");
  const std::int64_t saved = checkpoint_updates(checkpoint);
  EXPECT_GE(saved, before_stop);

  // Started again, it resumes on two ranks from that checkpoint; then it is cancelled.
  daemon.start();
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, static_cast<int>(saved) + 2)) << file_text(folder / "log");
  EXPECT_EQ(job_status(daemon.socket(), job)["starts"], 2);
  EXPECT_NE(file_text(folder / "log").find("resuming from"), std::string::npos);
  EXPECT_EQ(json::parse(file_text(folder / "mpi-spec.json"))["resume"], checkpoint.string());
  {
    Connection c(daemon.socket());
    EXPECT_TRUE(c.request({{"cmd", "cancel"}, {"job", job}}).value("ok", false));
  }
  const json end = watch_to_end(daemon.socket(), job);
  EXPECT_EQ(end.value("state", ""), "cancelled") << end.dump();
  EXPECT_GT(checkpoint_updates(checkpoint), saved);
  EXPECT_TRUE(none_within(folder.string(), 30)) << "a rank outlived its cancelled job";
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

TEST(DaemonOnHosts, AKilledRankFailsTheRunClearlyAndTheJobRestartsFromItsCheckpoint) {
  const fs::path dir = quadcrl::test::fresh_dir("qd_hosts_kill");
  fs::create_directories(dir);
  // One rank (whichever gets there first) dies at its 200th exchange, once.
  const quadcrl::test::ScopedEnvironment crash("QUADCRL_CRASH_AT", "mpi-exchange:200");
  const quadcrl::test::ScopedEnvironment once("QUADCRL_CRASH_ONCE", (dir / "crashed").string());
  quadcrl::test::Quadcrld daemon = daemon_with_mpirun(dir);
  std::string job;
  {
    Connection c(daemon.socket());
    json spec = two_rank_job("sync", 60'000);
    spec.erase("hosts");  // the same two ranks of one worker from a hostfile
    spec["workers"] = 1;
    std::ofstream(dir / "hosts") << "# this machine twice\nlocalhost slots=2\nlocalhost\n";
    spec["hostfile"] = (dir / "hosts").string();
    spec["checkpoint_every"] = 1;
    spec["max_respawns"] = 1;
    job = submit(c, spec);
  }
  const json end = watch_to_end(daemon.socket(), job);
  const std::string folder_log = file_text(daemon.job_dir(job) / "log");
  ASSERT_TRUE(fs::exists(dir / "crashed")) << "no rank reached the crash point: " << folder_log;
  EXPECT_EQ(end.value("state", ""), "done") << end.dump() << daemon.log() << folder_log;
  EXPECT_EQ(job_status(daemon.socket(), job)["starts"], 2);
  // The daemon says why it restarted: mpirun's exit code and its notice of the rank's signal.
  EXPECT_NE(daemon.log().find("mpirun exited with code 137"), std::string::npos) << daemon.log();
  EXPECT_NE(daemon.log().find("exited on signal 9"), std::string::npos) << daemon.log();
  EXPECT_NE(daemon.log().find("restarting it from its checkpoint (1 of 1"), std::string::npos) << daemon.log();
  EXPECT_NE(folder_log.find("resuming from"), std::string::npos) << folder_log;
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

TEST(DaemonOnHosts, RefusesAHostfileItCannotReadOrThatNamesABadHostAtSubmit) {
  const fs::path dir = quadcrl::test::fresh_dir("qd_hosts_refused");
  quadcrl::test::Quadcrld daemon = daemon_with_mpirun(dir);
  std::ofstream(dir / "bad") << "node1\n--mca\n";
  Connection c(daemon.socket());
  for (const std::string& hostfile : {(dir / "missing").string(), (dir / "bad").string(), dir.string()}) {
    json spec = two_rank_job("sync", 10'000);
    spec.erase("hosts");
    spec["hostfile"] = hostfile;
    const json r = c.request({{"cmd", "submit"}, {"spec", spec}});
    ASSERT_TRUE(r.contains("error")) << hostfile << " was taken: " << r.dump();
    EXPECT_EQ(r["error"].value("code", ""), "bad_field") << r.dump();
    EXPECT_EQ(r["error"].value("message", "").substr(0, 14), "spec.hostfile:") << r.dump();
  }
  EXPECT_EQ(c.request({{"cmd", "list"}})["jobs"].size(), 0u);
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

}  // namespace
