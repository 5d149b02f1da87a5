// Every crash point of faults/crash_point.hpp, hit for real: a daemon started with
// QUADCRL_CRASH_AT=<point> loses one process exactly there (QUADCRL_CRASH_ONCE: only the
// first to get there), and the promises hold afterwards —
//   - a job still runs to the end of its budget, from its last checkpoint: nothing beyond it
//     is lost, and checkpoints keep coming after the respawn;
//   - no checkpoint or memory file is torn (each loads, CRC checked);
//   - the job table agrees with the job folders;
//   - no segment and no process outlives the daemon.
// The switch in CrashPoints.PromisesHold has no default: a new point without a scenario is a
// compiler warning (-Wswitch), and the suite is instantiated over every point.
#include <sys/wait.h>

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "faults/crash_point.hpp"
#include "policy/checkpoint.hpp"
#include "test/daemon/daemons.hpp"
#include "test/daemon/promises.hpp"

namespace quadcrl::faults {
// Names the point in test output (instead of its bytes).
void PrintTo(const CrashPointName& point, std::ostream* out) { *out << point.name; }
}  // namespace quadcrl::faults

namespace quadcrl::test {
namespace {

namespace fs = std::filesystem;
using faults::CrashPoint;
using faults::CrashPointName;
using nlohmann::json;

// Arms a crash point for the daemons started while it lives (they inherit the variables);
// the once-file doubles as a marker: every process of the test carries its path in its
// environment, which is how leaked processes are found.
class ArmedCrash {
 public:
  ArmedCrash(const fs::path& dir, const std::string& at) : once_file_(dir / "crashed-once") {
    fs::create_directories(dir);
    ::setenv("QUADCRL_CRASH_AT", at.c_str(), 1);
    ::setenv("QUADCRL_CRASH_ONCE", once_file_.c_str(), 1);
  }
  ~ArmedCrash() {
    ::unsetenv("QUADCRL_CRASH_AT");
    ::unsetenv("QUADCRL_CRASH_ONCE");
  }
  bool fired() const { return fs::exists(once_file_); }
  const std::string& marker() const { return once_file_.native(); }

 private:
  fs::path once_file_;
};

bool killed_by_sigkill(int status) { return WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL; }

using Violations = std::vector<std::string>;

void expect_nothing_leaked(const ArmedCrash& crash, const std::vector<pid_t>& daemons) {
  EXPECT_EQ(leaked_processes(crash.marker()), Violations{});
  EXPECT_EQ(leaked_segments(daemons), Violations{});
}

void expect_table_agrees_with_folders(const fs::path& state) { EXPECT_EQ(table_disagreements(state), Violations{}); }

// The job's last checkpoint loads (its CRC holds) and covers the whole budget.
void expect_complete_checkpoint(const Quadcrld& daemon, const std::string& job, std::int64_t budget) {
  EXPECT_GE(policy::load_checkpoint(daemon.job_dir(job) / "checkpoint.qcrl").counters.env_steps, budget);  // throws if torn
}

constexpr std::int64_t kBudget = 40'000;  // 20 updates of 2,000 steps, a checkpoint every other

// A worker or the job process dies at the point; the job still finishes its budget.
void job_survives(const CrashPointName& point, const std::string& mode) {
  const fs::path dir = fresh_dir("qc_" + std::string(point.name));
  ArmedCrash crash(dir, std::string(point.name));
  Quadcrld daemon(dir);
  Connection c(daemon.socket());
  const std::string job = submit(c, cartpole_job(mode, kBudget));
  const json end = watch_to_end(daemon.socket(), job);
  const std::string job_log = file_text(daemon.job_dir(job) / "log");
  EXPECT_TRUE(crash.fired()) << "nothing passed through " << point.name << "\n" << job_log;
  EXPECT_EQ(state_of(end), "done") << end.dump() << "\n" << job_log << daemon.log();
  EXPECT_EQ(job_log.find("skipped"), std::string::npos) << job_log;
  expect_complete_checkpoint(daemon, job, kBudget);
  expect_table_agrees_with_folders(daemon.state_dir());
  const pid_t pid = daemon.pid();
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  expect_nothing_leaked(crash, {pid});
  fs::remove_all(dir);
}

// quadcrld dies on its n-th table save, n = 1..3 (at the submit, the job's start, its end);
// restarted, it holds a table that agrees with its folders and runs every job it admitted.
void job_table_survives(const CrashPointName& point) {
  for (int pass = 1; pass <= 3; ++pass) {
    SCOPED_TRACE("pass " + std::to_string(pass));
    const fs::path dir = fresh_dir("qc_" + std::string(point.name) + std::to_string(pass));
    ArmedCrash crash(dir, std::string(point.name) + ":" + std::to_string(pass));
    Quadcrld daemon(dir);
    std::vector<pid_t> daemons = {daemon.pid()};
    {
      Connection c(daemon.socket());
      const json reply = c.request({{"cmd", "submit"}, {"spec", cartpole_job("async", kBudget)}});
      if (reply.is_object() && reply.value("ok", false)) watch_to_end(daemon.socket(), reply["job"]);
    }
    // The end's save follows the end event (the disk thread saves after the watchers are told).
    EXPECT_TRUE(exits_within(daemon.pid(), 30)) << "quadcrld outlived its crash point";
    ASSERT_TRUE(crash.fired()) << "quadcrld saved its table fewer than " << pass << " times\n" << daemon.log();
    EXPECT_TRUE(killed_by_sigkill(daemon.wait()));
    daemon.start();
    daemons.push_back(daemon.pid());
    expect_table_agrees_with_folders(daemon.state_dir());
    for (const json& record : list_jobs(daemon.socket())) {
      EXPECT_EQ(state_of(watch_to_end(daemon.socket(), record["job"])), "done") << daemon.log();
      expect_complete_checkpoint(daemon, record["job"], kBudget);
    }
    Connection c(daemon.socket());  // now: a connection silent for --line-deadline is closed
    const std::string next = submit(c, cartpole_job("async", 4'000));
    EXPECT_EQ(state_of(watch_to_end(daemon.socket(), next)), "done") << daemon.log();
    expect_table_agrees_with_folders(daemon.state_dir());
    EXPECT_EQ(daemon.stop(), 0) << daemon.log();
    expect_nothing_leaked(crash, daemons);
    fs::remove_all(dir);
  }
}

// quadcrld dies checking the file a submit names (on its vetting thread, before the job is
// recorded); restarted, it knows no such job, keeps no folder of it and takes the next submit.
void submit_check_survives(const CrashPointName& point) {
  const fs::path dir = fresh_dir("qc_" + std::string(point.name));
  ArmedCrash crash(dir, std::string(point.name));
  Quadcrld daemon(dir);
  std::vector<pid_t> daemons = {daemon.pid()};
  json spec = cartpole_job("async", kBudget);
  spec["resume"] = (dir / "daemon.log").string();  // never opened: the daemon dies first
  EXPECT_TRUE(Connection(daemon.socket()).request({{"cmd", "submit"}, {"spec", spec}}).is_null()) << "the submit was answered";
  ASSERT_TRUE(crash.fired()) << "quadcrld checked no file of the submit\n" << daemon.log();
  EXPECT_TRUE(killed_by_sigkill(daemon.wait()));
  daemon.start();
  daemons.push_back(daemon.pid());
  EXPECT_EQ(list_jobs(daemon.socket()), json::array());
  expect_table_agrees_with_folders(daemon.state_dir());
  Connection c(daemon.socket());
  EXPECT_EQ(submit(c, cartpole_job("async", 4'000)), "job-1");
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  expect_nothing_leaked(crash, daemons);
  fs::remove_all(dir);
}

// soiamd dies in its second save; restarted, it holds the first save, intact.
void memory_survives(const CrashPointName& point) {
  const fs::path dir = fresh_dir("qc_" + std::string(point.name));
  ArmedCrash crash(dir, std::string(point.name) + ":2");
  Soiamd daemon(dir);
  Connection c(daemon.socket());
  ASSERT_TRUE(c.request({{"cmd", "learn"}, {"samples", steady_samples(10, 2.0, 0.5)}}).value("ok", false));
  ASSERT_TRUE(c.request({{"cmd", "save"}}).value("ok", false));
  const json saved = Connection(daemon.socket()).request({{"cmd", "stats"}})["networks"];
  ASSERT_TRUE(c.request({{"cmd", "learn"}, {"samples", steady_samples(10, -2.0, -0.25)}}).value("ok", false));
  EXPECT_TRUE(c.request({{"cmd", "save"}}).is_null()) << "the save that should have died answered";
  ASSERT_TRUE(crash.fired()) << "soiamd saved its memory without passing through " << point.name;
  EXPECT_TRUE(killed_by_sigkill(daemon.wait()));
  daemon.start();
  EXPECT_EQ(Connection(daemon.socket()).request({{"cmd", "stats"}})["networks"], saved) << daemon.log();
  const pid_t pid = daemon.pid();
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  expect_nothing_leaked(crash, {pid});
  fs::remove_all(dir);
}

class CrashPoints : public testing::TestWithParam<CrashPointName> {};

TEST_P(CrashPoints, PromisesHold) {
  const CrashPointName& point = GetParam();
  switch (point.point) {
    case CrashPoint::kSyncPublish:
      return job_survives(point, "sync");
    case CrashPoint::kStatisticsLock:
    case CrashPoint::kParameterAdd:
    case CrashPoint::kMetricsRingWrite:
    case CrashPoint::kCheckpointWrite:
    case CrashPoint::kCheckpointRotate:
      return job_survives(point, "async");
    case CrashPoint::kJobTableSave:
      return job_table_survives(point);
    case CrashPoint::kMemorySave:
      return memory_survives(point);
    case CrashPoint::kSubmitCheck:
      return submit_check_survives(point);
    case CrashPoint::kMpiExchange:  // only in jobs under mpirun, which quadcrld does not start yet
      GTEST_SKIP() << "test/workers/mpi/mpi_training_test.cpp kills a rank here";
  }
}

std::string test_name(const testing::TestParamInfo<CrashPointName>& info) {
  std::string name(info.param.name);
  for (char& ch : name)
    if (ch == '-') ch = '_';
  return name;
}

INSTANTIATE_TEST_SUITE_P(EveryPoint, CrashPoints, testing::ValuesIn(faults::kCrashPoints), test_name);

}  // namespace
}  // namespace quadcrl::test
