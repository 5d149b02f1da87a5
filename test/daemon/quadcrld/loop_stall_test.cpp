// quadcrld's loop never blocks: requests are answered at once while the slow work of other
// requests is in flight — a submit whose three files take a second each to open (a hung file
// system, held open by QUADCRL_STALL_AT=submit-check), table saves that take three seconds
// each (a slow disk, QUADCRL_STALL_AT=job-table-save), and a previous daemon's job
// process that ignores SIGTERM (a real process, adopted, not waited for).
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "core/process_identity.hpp"
#include "test/daemon/daemons.hpp"
#include "test/daemon/process_helpers.hpp"

namespace quadcrl::test {
namespace {
using quadcrl::test::job_record;
using quadcrl::test::write_job_record;

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

// A process that ignores SIGTERM, as a job process still writing its last checkpoint would
// keep running past it; SIGKILL ends it.
pid_t stubborn_process() {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::signal(SIGTERM, SIG_IGN);
    ::sleep(120);
    ::_exit(0);
  }
  return pid;
}

// The record of a daemon that died while `job` ran as `runner`.
void record_running(const fs::path& state, const std::string& job, pid_t runner) {
  json record = job_record(state, job);
  record["state"] = "running";
  record["runner_pid"] = runner;
  record["runner_start_ticks"] = process_start_ticks(runner);
  write_job_record(state, record);
}

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

TEST(QuadcrldLoop, AnswersAtOnceWhileFilesSavesAndAStoppingJobAreInFlight) {
  const fs::path dir = fresh_dir("qd_loop_stall");
  std::string adopted;
  {
    Quadcrld first(dir);
    Connection c(first.socket());
    adopted = submit(c, cartpole_job("serial", 4'000));
    ASSERT_EQ(state_of(watch_to_end(first.socket(), adopted)), "done");
    EXPECT_EQ(first.stop(), 0);
  }
  const pid_t runner = stubborn_process();
  record_running(dir / "state", adopted, runner);
  for (const char* name : {"resume.qcrl", "demos.csv", "hosts"}) std::ofstream(dir / name) << "not what it should be\n";

  const ScopedEnvironment slow("QUADCRL_STALL_AT", "submit-check:1000,job-table-save:3000");
  const Clock::time_point started = Clock::now();
  Quadcrld daemon(dir);
  const double start_s = seconds_since(started);

  // A plain submit (its save takes 3 s) and one naming three files (3 s to vet), each on
  // its own connection: their answers come when the work is done.
  Connection plain(daemon.socket()), with_files(daemon.socket());
  ASSERT_TRUE(plain.send_raw(json{{"cmd", "submit"}, {"v", 1}, {"spec", cartpole_job("serial", 4'000)}}.dump() + "\n"));
  json spec = cartpole_job("serial", 4'000);
  spec["resume"] = (dir / "resume.qcrl").string();
  spec["warm_start"] = (dir / "demos.csv").string();
  spec["hostfile"] = (dir / "hosts").string();
  ASSERT_TRUE(with_files.send_raw(json{{"cmd", "submit"}, {"v", 1}, {"spec", spec}}.dump() + "\n"));

  Connection lister(daemon.socket());
  double longest_s = 0;
  int lists = 0;
  json last;
  for (const Clock::time_point begin = Clock::now(); seconds_since(begin) < 2.5; ++lists) {
    const Clock::time_point asked = Clock::now();
    last = lister.request({{"cmd", "list"}});
    longest_s = std::max(longest_s, seconds_since(asked));
    ASSERT_TRUE(last.value("ok", false)) << last.dump() << daemon.log();
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_LT(start_s, 5.0) << "the daemon waited for the stopping job process before it served";
  EXPECT_LT(longest_s, 0.25) << "a list waited " << longest_s << " s among " << lists << "\n" << daemon.log();
  // Meanwhile the adopted job stays running, and neither submit is shown before it is answered.
  ASSERT_EQ(last["jobs"].size(), 1u) << last.dump();
  EXPECT_EQ(last["jobs"][0]["state"], "running");

  const json refused = with_files.reply(10);
  EXPECT_EQ(reply_error_code(refused), "bad_field") << refused.dump();
  const json queued = plain.reply(10);
  ASSERT_TRUE(queued.value("ok", false)) << queued.dump() << daemon.log();
  EXPECT_EQ(queued["job"], "job-2");

  ::kill(runner, SIGKILL);
  ::waitpid(runner, nullptr, 0);
  EXPECT_EQ(state_of(watch_to_end(daemon.socket(), adopted)), "done") << daemon.log();
  EXPECT_EQ(state_of(watch_to_end(daemon.socket(), "job-2")), "done") << daemon.log();
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  fs::remove_all(dir);
}

// A submit is answered once its job is saved; a request sent behind it, in the same write,
// waits for that answer: replies keep the order of requests.
TEST(QuadcrldLoop, ARequestPipelinedBehindASubmitIsAnsweredAfterIt) {
  const fs::path dir = fresh_dir("qd_loop_order");
  const ScopedEnvironment slow("QUADCRL_STALL_AT", "job-table-save:500");
  Quadcrld daemon(dir);
  Connection c(daemon.socket());
  const std::string submit_line = json{{"cmd", "submit"}, {"v", 1}, {"spec", cartpole_job("serial", 2'000)}}.dump();
  ASSERT_TRUE(c.send_raw(submit_line + "\n" + json{{"cmd", "list"}, {"v", 1}}.dump() + "\n"));
  const json first = c.reply(10), second = c.reply(10);
  EXPECT_EQ(first.value("job", ""), "job-1") << first.dump();
  ASSERT_TRUE(second.contains("jobs")) << second.dump();
  EXPECT_EQ(second["jobs"].size(), 1u) << second.dump();
  EXPECT_EQ(state_of(watch_to_end(daemon.socket(), "job-1")), "done") << daemon.log();
  EXPECT_EQ(daemon.stop(), 0) << daemon.log();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace quadcrl::test
