// quadcrld end to end, with the real daemon and job processes on a private socket and state
// directory: jobs run and finish, hostile input is refused without harm, many clients are
// served at once, killed workers, job processes and daemons are recovered from (no segment or
// process left), a full disk and a death mid-save of the job table lose nothing, strangers
// are refused, and the systemd units (quadcrld's and soiamd's) verify.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <random>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "policy/checkpoint.hpp"
#include "test/daemon/daemons.hpp"
#include "test/daemon/process_helpers.hpp"
#include "test/daemon/promises.hpp"
#include "test/policy/same_training_state.hpp"
#include "workers/jobs/job_spec.hpp"

namespace {

using quadcrl::test::children_of;
using quadcrl::test::Connection;
using quadcrl::test::file_text;
using quadcrl::test::job_record;
using quadcrl::test::job_record_file;
using quadcrl::test::write_job_record;

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

using Daemon = quadcrl::test::Quadcrld;
using quadcrl::test::cartpole_job;
using quadcrl::test::job_status;
using quadcrl::test::kQuadcrld;
using quadcrl::test::running_job;
using quadcrl::test::state_of;
using quadcrl::test::submit;
using quadcrl::test::wait_for_updates;
using quadcrl::test::watch_to_end;

fs::path fresh_dir(const std::string& name) { return quadcrl::test::fresh_dir("qd_" + name); }

// The shared-memory segments in /dev/shm of the jobs the daemon of `pid` started.
std::vector<std::string> segments_of(pid_t daemon) {
  const std::string prefix = "quadcrl.d" + std::to_string(daemon) + "-";
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator("/dev/shm"))
    if (entry.path().filename().string().starts_with(prefix)) names.push_back(entry.path().filename());
  return names;
}

TEST(Daemon, RunsASubmittedJobLikeTrain) {
  const fs::path dir = fresh_dir("run");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const std::string job = submit(c, cartpole_job("async", 40'000));
  const json end = watch_to_end(daemon.socket(), job);
  EXPECT_EQ(end.value("state", ""), "done") << end.dump() << daemon.log();
  std::ifstream metrics(daemon.job_dir(job) / "metrics.csv");
  std::string header;
  std::getline(metrics, header);
  EXPECT_EQ(header, "wall_s,env_steps,updates,mean_return,mean_episode_s,kl,entropy,value_loss,steps_per_s");
  EXPECT_GE(quadcrl::policy::load_checkpoint(daemon.job_dir(job) / "checkpoint.qcrl").counters.env_steps, 40'000);
  const json rows = c.request({{"cmd", "metrics"}, {"job", job}, {"rows", 3}});
  EXPECT_EQ(rows["rows"].size(), 3u);
  EXPECT_EQ(rows["columns"][1], "env_steps");
  EXPECT_EQ(c.request({{"cmd", "cancel"}, {"job", job}})["error"]["code"], "invalid_state");
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// What the dashboard draws: each progress event carries the update's KL, entropy and value
// loss, and `metrics` reads eval.csv as it reads metrics.csv.
TEST(Daemon, ProgressEventsCarryTheUpdatesFiguresAndMetricsReadsTheEvaluations) {
  const fs::path dir = fresh_dir("figures");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  json spec = cartpole_job("serial", 8'000);
  spec["eval_every"] = 1;
  spec["eval_episodes"] = 1;
  const std::string job = submit(c, spec);
  Connection watcher(daemon.socket());
  json event = watcher.request({{"cmd", "watch"}, {"job", job}});
  while (!event.is_null() && event.value("event", "") == "watching") event = watcher.reply(120);
  ASSERT_EQ(event.value("event", ""), "progress") << event.dump() << daemon.log();
  for (const char* field : {"kl", "entropy", "value_loss"})
    EXPECT_TRUE(event[field].is_number()) << field << ": " << event.dump();
  EXPECT_EQ(watch_to_end(daemon.socket(), job).value("state", ""), "done") << daemon.log();
  const json evaluations = c.request({{"cmd", "metrics"}, {"job", job}, {"rows", 2}, {"file", "eval"}});
  ASSERT_TRUE(evaluations.value("ok", false)) << evaluations.dump();
  EXPECT_EQ(evaluations["columns"][3], "eval_mean_return");
  EXPECT_EQ(evaluations["rows"].size(), 2u) << evaluations.dump();
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// Its state — the job table, each job's spec, checkpoints, metrics and log — is the daemon's
// and its group's: nothing there is open to other users.
// A queued job cancelled never starts: the reply, its watchers and the saved table say so, and
// the running job goes on.
// A cancel acknowledged is on disk: a daemon killed right after it, while the job process is
// still stopping (its last checkpoint held for 3 s), restarts to find the job cancelled, not
// resumed. Table saves take a second, so an answer sent before the save would be seen.
TEST(Daemon, ACancelSurvivesTheDaemonDyingBeforeTheJobStops) {
  const fs::path dir = fresh_dir("cancel_then_die");
  std::string job;
  {
    const quadcrl::test::ScopedEnvironment slow("QUADCRL_STALL_AT", "checkpoint-write:3000,job-table-save:1000");
    Daemon daemon(dir);
    Connection c(daemon.socket());
    json spec = cartpole_job("async", 10'000'000);
    spec["checkpoint_every"] = 1'000'000;  // only the stop's checkpoint is held
    job = submit(c, spec);
    ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 1));
    const json cancelled = c.request({{"cmd", "cancel"}, {"job", job}});
    ASSERT_TRUE(cancelled.value("ok", false)) << cancelled.dump();
    daemon.kill9();
  }
  Daemon restarted(dir);
  EXPECT_EQ(state_of(watch_to_end(restarted.socket(), job)), "cancelled") << restarted.log();
  EXPECT_EQ(job_status(restarted.socket(), job).value("starts", 0), 1) << "the cancelled job started again";
  EXPECT_EQ(restarted.stop(), 0);
  fs::remove_all(dir);
}

TEST(Daemon, AQueuedJobCancelledEndsAtOnceAndIsRecorded) {
  const fs::path dir = fresh_dir("cancel_queued");
  Daemon daemon(dir);  // --max-jobs 1: the second job waits
  Connection c(daemon.socket());
  const std::string running = submit(c, cartpole_job("serial", 100'000'000));
  const std::string queued = submit(c, cartpole_job("serial", 4'000));
  ASSERT_EQ(job_status(daemon.socket(), queued)["state"], "queued");
  Connection watcher(daemon.socket());
  ASSERT_EQ(watcher.request({{"cmd", "watch"}, {"job", queued}})["event"], "watching");
  EXPECT_EQ(c.request({{"cmd", "cancel"}, {"job", queued}})["state"], "cancelled");
  const json end = watcher.reply(10);
  EXPECT_EQ(end.value("event", ""), "end") << end.dump();
  EXPECT_EQ(state_of(end), "cancelled") << end.dump();
  EXPECT_EQ(job_status(daemon.socket(), running)["state"], "running");
  c.request({{"cmd", "cancel"}, {"job", running}});
  EXPECT_EQ(watch_to_end(daemon.socket(), running)["state"], "cancelled");
  EXPECT_EQ(daemon.stop(), 0);
  const json record = job_record(dir / "state", queued);
  EXPECT_EQ(record["state"], "cancelled") << record.dump();
  EXPECT_EQ(record["starts"], 0) << "the cancelled job started";
  fs::remove_all(dir);
}

TEST(Daemon, StateIsPrivateToItsUserAndGroup) {
  const fs::path dir = fresh_dir("private");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  json spec = cartpole_job("serial", 4'000);
  spec["eval_every"] = 1;
  const std::string job = submit(c, spec);
  EXPECT_EQ(watch_to_end(daemon.socket(), job).value("state", ""), "done");
  EXPECT_TRUE(fs::exists(daemon.job_dir(job) / "best.qcrl"));
  EXPECT_EQ(quadcrl::test::open_to_others(dir / "state"), std::vector<std::string>{});
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

TEST(Daemon, TwoDaemonsRunTheirJobsSideBySide) {
  // Both name their first job job-1: their shared-memory segments must not collide.
  const fs::path a_dir = fresh_dir("side_a"), b_dir = fresh_dir("side_b");
  Daemon a(a_dir), b(b_dir);
  Connection ca(a.socket()), cb(b.socket());
  const std::string ja = submit(ca, cartpole_job("async", 120'000)), jb = submit(cb, cartpole_job("sync", 120'000));
  EXPECT_EQ(ja, jb);
  // They overlap: both have counted an update while both run, each in a segment of its own.
  ASSERT_TRUE(wait_for_updates(a.socket(), ja, 1));
  ASSERT_TRUE(wait_for_updates(b.socket(), jb, 1));
  EXPECT_EQ(job_status(a.socket(), ja)["state"], "running") << "a's job ended before b's counted an update";
  EXPECT_EQ(segments_of(a.pid()).size(), 1u);
  EXPECT_EQ(segments_of(b.pid()).size(), 1u);
  EXPECT_EQ(watch_to_end(a.socket(), ja)["state"], "done") << file_text(a.job_dir(ja) / "log");
  EXPECT_EQ(watch_to_end(b.socket(), jb)["state"], "done") << file_text(b.job_dir(jb) / "log");
  EXPECT_EQ(a.stop(), 0);
  EXPECT_EQ(b.stop(), 0);
  fs::remove_all(a_dir);
  fs::remove_all(b_dir);
}

// A second daemon on the same state directory (another socket) refuses to start, naming the
// first's pid, and touches nothing: the first's job runs on, in its one segment.
TEST(Daemon, ASecondDaemonOnTheSameStateDirectoryRefusesToStart) {
  const fs::path dir = fresh_dir("two_on_one_state");
  Daemon first(dir);
  Connection c(first.socket());
  const std::string job = running_job(c, first.socket(), cartpole_job("async", 10'000'000));
  quadcrl::test::Process second;
  second.start({kQuadcrld, "--socket", (dir / "second.sock").string(), "--state-dir", first.state_dir().string()},
               dir / "second.log");
  ASSERT_TRUE(quadcrl::test::exits_within(second.pid(), 10)) << "the second daemon runs: " << file_text(dir / "second.log");
  const int status = second.wait();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status;
  EXPECT_NE(file_text(dir / "second.log").find("is in use by pid " + std::to_string(first.pid())), std::string::npos)
      << file_text(dir / "second.log");
  const int updates = job_status(first.socket(), job).value("updates", 0);
  ASSERT_TRUE(wait_for_updates(first.socket(), job, updates + 1)) << "the first daemon's job stopped";
  EXPECT_EQ(segments_of(first.pid()).size(), 1u);
  EXPECT_EQ(c.request({{"cmd", "cancel"}, {"job", job}}).value("ok", false), true);
  EXPECT_EQ(first.stop(), 0);
  fs::remove_all(dir);
}

TEST(Daemon, ClientCommandsDriveIt) {
  const fs::path dir = fresh_dir("client");
  Daemon daemon(dir);
  const std::string q = std::string(QUADCRL_BINARY_DIR) + "/bin/quadcrl";
  const std::string socket = " --socket " + daemon.socket();
  auto run = [&](const std::string& args, std::string* out = nullptr) {
    const std::string file = (dir / "out").string();
    const int status = std::system((q + " " + args + " > " + file + " 2>&1").c_str());
    if (out) *out = file_text(file);
    return WEXITSTATUS(status);
  };
  std::string out;
  ASSERT_EQ(run("submit --task cartpole --policy mlp --mode async --workers 2 --batch-steps 2000 --max-steps 20000 --watch"
                " --json" +
                    socket,
                &out),
            0)
      << out;
  EXPECT_NE(out.find("\"event\":\"end\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"state\":\"done\""), std::string::npos) << out;
  ASSERT_EQ(run("status job-1 --json" + socket, &out), 0) << out;
  EXPECT_EQ(json::parse(out)["job"]["state"], "done");
  ASSERT_EQ(run("list" + socket, &out), 0);
  EXPECT_NE(out.find("job-1"), std::string::npos) << out;
  ASSERT_EQ(run("metrics job-1 --rows 2 --json" + socket, &out), 0) << out;
  const json metrics = json::parse(out);
  ASSERT_EQ(metrics["rows"].size(), 2u) << out;
  EXPECT_EQ(metrics["columns"][1], "env_steps");
  ASSERT_EQ(run("metrics job-1 --rows 2" + socket, &out), 0) << out;  // a header and the same two rows
  std::istringstream table(out);
  std::vector<std::vector<std::string>> cells;
  for (std::string line; std::getline(table, line);) {
    std::istringstream words(line);
    cells.emplace_back(std::istream_iterator<std::string>(words), std::istream_iterator<std::string>());
  }
  ASSERT_EQ(cells.size(), 3u) << out;
  EXPECT_EQ(cells[0][1], "env_steps") << out;
  EXPECT_EQ(cells[2][1], std::to_string(metrics["rows"][1][1].get<long long>())) << out;
  EXPECT_EQ(run("metrics job-1 --rows 0" + socket, &out), 2) << out;  // refused by the daemon
  EXPECT_NE(out.find("rows"), std::string::npos) << out;
  ASSERT_EQ(run("eval --job job-1 --episodes 2 --json" + socket, &out), 0) << out;
  EXPECT_TRUE(json::parse(out).contains("mean_return")) << out;
  EXPECT_EQ(run("cancel job-1" + socket, &out), 2) << out;  // already done: refused
  EXPECT_NE(out.find("invalid_state"), std::string::npos) << out;
  EXPECT_EQ(run("watch job-77" + socket, &out), 2) << out;
  EXPECT_NE(out.find("not_found"), std::string::npos) << out;
  EXPECT_EQ(run("submit --workers 0" + socket), 2);  // refused by the client
  // A serial job's rollout threads are cores too: 5 of them exceed the daemon's 4.
  EXPECT_EQ(run("submit --task cartpole --mode serial --rollout-threads 5" + socket, &out), 2) << out;
  EXPECT_NE(out.find("rollout_threads) exceeds this daemon's 4 workers"), std::string::npos) << out;
  EXPECT_EQ(run("list --socket " + (dir / "nobody.sock").string(), &out), 1);  // no daemon there
  EXPECT_NE(out.find("cannot reach quadcrld"), std::string::npos) << out;
  EXPECT_EQ(run("shutdown" + socket), 0);
  EXPECT_EQ(daemon.wait(), 0);
  fs::remove_all(dir);
}

// Requests that must all be refused, built from a seed.
std::vector<std::string> hostile_requests(int n) {
  std::mt19937_64 rng(42);
  auto pick = [&](int k) { return static_cast<int>(rng() % static_cast<std::uint64_t>(k)); };
  const std::vector<std::string> fields = {"workers", "batch_steps", "max_steps", "seed",  "max_kl",
                                           "task",    "mode",        "wind",      "resume"};
  const std::vector<std::string> bad_values = {"-1",
                                               "0",
                                               "2.5",
                                               "1e400",
                                               "-1e400",
                                               "\"7\"",
                                               "null",
                                               "[]",
                                               "{}",
                                               "true",
                                               "99999999999999999999999",
                                               "\"../../etc\"",
                                               "\"/a/../b\"",
                                               "[1,2]",
                                               "\"\""};
  std::vector<std::string> out;
  for (int i = 0; i < n; ++i) {
    switch (i % 8) {
      case 0: {  // broken JSON
        std::string s = "{\"v\":1,\"cmd\":\"";
        for (int k = pick(40); k > 0; --k) s.push_back(static_cast<char>(32 + pick(95)));
        out.push_back(s);
        break;
      }
      case 1:
        out.push_back(std::to_string(rng()) + "," + std::to_string(pick(100)));
        break;  // not an object
      case 2:
        out.push_back(R"({"v":)" + std::to_string(2 + pick(1000)) + R"(,"cmd":"list"})");
        break;
      case 3:
        out.push_back(R"({"v":1,"cmd":"x)" + std::to_string(rng()) + "\"}");
        break;
      case 4: {
        const std::string value = bad_values[pick(static_cast<int>(bad_values.size()))];
        const std::string field = fields[pick(static_cast<int>(fields.size()))];
        // Skip the few (field, value) pairs that are valid ("0" for a seed, "\"\"" for resume).
        if ((field == "seed" && value == "0") || (field == "resume" && value == "\"\"")) {
          --i;
          continue;
        }
        out.push_back(R"({"v":1,"cmd":"submit","spec":{")" + field + "\":" + value + "}}");
        break;
      }
      case 5:
        out.push_back(R"({"v":1,"cmd":"status","job":"job-1/../../)" + std::to_string(pick(1000)) + "\"}");
        break;
      case 6:
        out.push_back(R"({"v":1,"cmd":"submit","spec":{"f)" + std::to_string(rng()) + "\":1}}");
        break;
      case 7:
        out.push_back(R"({"v":1,"cmd":"watch","job":"job-)" + std::to_string(1000 + pick(1000)) + "\"}");
        break;
    }
  }
  return out;
}

TEST(Daemon, RefusesAThousandHostileRequestsAndStaysUp) {
  const fs::path dir = fresh_dir("hostile");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  int refused = 0;
  for (const std::string& line : hostile_requests(1000)) {
    ASSERT_TRUE(c.send_raw(line + "\n"));
    const json r = c.reply();
    ASSERT_FALSE(r.is_null()) << line;
    EXPECT_FALSE(r.value("ok", true)) << line;
    EXPECT_FALSE(r["error"].value("code", "").empty()) << line;
    EXPECT_FALSE(r["error"].value("message", "").empty()) << line;
    refused += !r.value("ok", true);
  }
  EXPECT_EQ(refused, 1000);
  {  // 10 MiB without a newline: refused, and only that connection is closed
    Connection big(daemon.socket());
    big.send_raw(std::string(10 << 20, 'a'));
    const json r = big.reply();
    EXPECT_EQ(r["error"]["code"], "line_too_long");
    EXPECT_TRUE(big.reply(2).is_null());
  }
  EXPECT_EQ(c.request({{"cmd", "list"}})["jobs"].size(), 0u);  // still up; nothing was queued
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

TEST(Daemon, ServesFiftyConcurrentClientsDuringAJob) {
  const fs::path dir = fresh_dir("clients");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const std::string job = running_job(c, daemon.socket(), cartpole_job("async", 100'000'000));
  std::atomic<int> served{0};
  std::vector<std::thread> clients;
  for (int k = 0; k < 50; ++k)
    clients.emplace_back([&] {
      Connection mine(daemon.socket());
      const json status = mine.request({{"cmd", "status"}, {"job", job}});
      const json watching = mine.request({{"cmd", "watch"}, {"job", job}});
      const json progress = mine.reply(60);
      if (status["job"]["state"] == "running" && watching["event"] == "watching" && progress["event"] == "progress") ++served;
    });
  for (std::thread& t : clients) t.join();
  EXPECT_EQ(served.load(), 50);
  EXPECT_EQ(c.request({{"cmd", "cancel"}, {"job", job}})["state"], "running");
  EXPECT_EQ(watch_to_end(daemon.socket(), job)["state"], "cancelled");
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

TEST(Daemon, KilledWorkerIsRespawnedAndTheJobCompletes) {
  const fs::path dir = fresh_dir("worker");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const std::string job = submit(c, cartpole_job("sync", 80'000));
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 2));
  const pid_t runner = job_status(daemon.socket(), job)["runner_pid"];
  const std::vector<pid_t> workers = children_of(runner);
  ASSERT_EQ(workers.size(), 2u);
  ASSERT_EQ(::kill(workers[1], SIGKILL), 0);
  EXPECT_EQ(watch_to_end(daemon.socket(), job)["state"], "done") << file_text(daemon.job_dir(job) / "log");
  EXPECT_NE(file_text(daemon.job_dir(job) / "log").find("killed by signal 9; respawning"), std::string::npos);
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// The job process's pid once the job runs under a process other than `previous`.
pid_t runner_other_than(const std::string& socket, const std::string& job, pid_t previous) {
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  for (pid_t runner = 0; Clock::now() < deadline; std::this_thread::sleep_for(std::chrono::milliseconds(20)))
    if ((runner = job_status(socket, job).value("runner_pid", 0)) > 0 && runner != previous) return runner;
  return 0;
}

TEST(Daemon, KilledJobProcessRestartsFromItsCheckpointWithinItsBudget) {
  const fs::path dir = fresh_dir("runner");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  json spec = cartpole_job("async", 100'000'000);
  spec["max_respawns"] = 1;
  const std::string job = submit(c, spec);
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 2));
  const pid_t first = runner_other_than(daemon.socket(), job, 0);
  ASSERT_EQ(::kill(first, SIGKILL), 0);
  const pid_t second = runner_other_than(daemon.socket(), job, first);
  ASSERT_GT(second, 0) << daemon.log();
  EXPECT_NE(daemon.log().find("killed by signal 9; restarting it from its checkpoint (1 of 1 in the last 60 s)"),
            std::string::npos)
      << daemon.log();
  EXPECT_EQ(job_status(daemon.socket(), job)["starts"], 2);
  ASSERT_EQ(::kill(second, SIGKILL), 0);  // the second within the window: one more than the budget
  const json end = watch_to_end(daemon.socket(), job);
  EXPECT_EQ(end.value("state", ""), "failed");
  EXPECT_NE(end.value("error", "").find("giving up: 1 restarts in the last 60 s already"), std::string::npos) << end.dump();
  EXPECT_NE(end.value("error", "").find("its last checkpoint is kept"), std::string::npos) << end.dump();
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// A serial job whose plugin's step() never returns, stopping within `stop_timeout` = 1 s.
json stuck_job() {
  json spec = cartpole_job("serial", 1'000'000);
  spec["task"] = "plugin:" + std::string(QUADCRL_BINARY_DIR) + "/test/libquadcrl_test_plugin_hangs.so";
  spec["stop_timeout"] = 1.0;
  return spec;
}

// Its process group: the job process and what it forked.
bool group_gone_within(pid_t leader, double seconds) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
  for (; ::kill(-leader, 0) == 0; std::this_thread::sleep_for(std::chrono::milliseconds(20)))
    if (Clock::now() > deadline) return false;
  return true;
}

// A daemon with stuck_job() in its first step().
class StuckJob : public testing::Test {
 protected:
  void SetUp() override {
    daemon_.emplace(dir_);
    c_.emplace(daemon_->socket());
    job_ = submit(*c_, stuck_job());
    runner_ = runner_other_than(daemon_->socket(), job_, 0);
    ASSERT_GT(runner_, 0) << daemon_->log();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  void TearDown() override { fs::remove_all(dir_); }

  const fs::path dir_ = fresh_dir("stuck_job");
  std::optional<Daemon> daemon_;
  std::optional<Connection> c_;
  std::string job_;
  pid_t runner_ = 0;
};

// User code that never returns cannot hold a job: cancelled, it ends cancelled within its
// stop_timeout, its processes gone.
TEST_F(StuckJob, IsCancelledWithinItsStopTimeout) {
  const auto cancelled_at = Clock::now();
  ASSERT_TRUE(c_->request({{"cmd", "cancel"}, {"job", job_}}).value("ok", false));
  EXPECT_EQ(state_of(watch_to_end(daemon_->socket(), job_)), "cancelled") << daemon_->log();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - cancelled_at).count(), 5.0);
  EXPECT_TRUE(group_gone_within(runner_, 5)) << "the job's processes outlived it";
  EXPECT_EQ(daemon_->stop(), 0);
}

// A daemon killed by kill -9 leaves no stuck job behind: told to stop by its parent's death
// (PR_SET_PDEATHSIG), the job process ends within its stop_timeout.
TEST_F(StuckJob, EndsWithinItsStopTimeoutWhenTheDaemonDies) {
  daemon_->kill9();
  EXPECT_TRUE(group_gone_within(runner_, 5)) << "the stuck job outlived its daemon";
}

// Stuck past its max_seconds, a job is told to stop stop_timeout later and fails saying why.
TEST(Daemon, AJobStuckPastItsMaxSecondsFailsSayingSo) {
  const fs::path dir = fresh_dir("stuck_budget");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  json spec = stuck_job();
  spec["max_seconds"] = 1.0;
  const std::string job = submit(c, spec);
  const json end = watch_to_end(daemon.socket(), job);
  EXPECT_EQ(state_of(end), "failed") << end.dump();
  EXPECT_NE(end.value("error", "").find("did not stop within 1 s (stop_timeout)"), std::string::npos) << end.dump();
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// Stuck in its first step(), a job with a heartbeat_timeout of 1 s is not left hanging until its
// budget: serial, the job process ends itself saying why; async, its runner kills the silent
// workers, respawns them, and gives up past max_respawns.
TEST(Daemon, AJobStuckPastItsHeartbeatTimeoutFailsSayingSo) {
  const fs::path dir = fresh_dir("stuck_heartbeat");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  for (const std::string mode : {"serial", "async"}) {
    json spec = stuck_job();
    spec["mode"] = mode;
    spec["heartbeat_timeout"] = 1.0;
    spec["max_respawns"] = 0;
    const std::string job = submit(c, spec);
    const json end = watch_to_end(daemon.socket(), job);
    EXPECT_EQ(state_of(end), "failed") << end.dump();
    EXPECT_NE(end.value("error", "").find("finished no update for 1 s (heartbeat_timeout)"), std::string::npos)
        << mode << ": " << end.dump();
  }
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// A full /dev/shm (a 64-KiB tmpfs on it, in the daemon's own mount namespace): the job fails
// at once, naming it, instead of dying by SIGBUS and restarting over its budget.
TEST(Daemon, AFullDevShmFailsTheJobOnceAndClearly) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root: it runs the daemon in a mount namespace with a 64-KiB /dev/shm";
  const fs::path dir = fresh_dir("full_dev_shm");
  fs::create_directories(dir);
  const std::string socket = (dir / "sock").string();
  quadcrl::test::Process daemon;
  daemon.start({"/usr/bin/unshare", "--mount", "--propagation", "private", "sh", "-c",
                "mount -t tmpfs -o size=64k tmpfs /dev/shm && exec " + kQuadcrld + " --socket " + socket + " --state-dir " +
                    (dir / "state").string()},
               dir / "daemon.log");
  ASSERT_TRUE(quadcrl::test::wait_for_answer(socket, 20)) << file_text(dir / "daemon.log");
  Connection c(socket);
  const std::string job = submit(c, cartpole_job("async", 100'000));
  const json end = watch_to_end(socket, job);
  EXPECT_EQ(state_of(end), "failed") << end.dump();
  EXPECT_NE(end.value("error", "").find("/dev/shm is full"), std::string::npos) << end.dump();
  EXPECT_EQ(job_status(socket, job).value("starts", 0), 1) << file_text(dir / "daemon.log");
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// A job whose process dies before its first checkpoint, each time (where it writes it), fails
// saying it has none to keep.
TEST(Daemon, AJobThatDiesBeforeItsFirstCheckpointFailsSayingItHasNone) {
  const fs::path dir = fresh_dir("no_checkpoint");
  const quadcrl::test::ScopedEnvironment crash("QUADCRL_CRASH_AT", "checkpoint-write");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  json spec = cartpole_job("async", 100'000'000);
  spec["max_respawns"] = 1;
  const std::string job = submit(c, spec);
  const json end = watch_to_end(daemon.socket(), job);
  EXPECT_EQ(state_of(end), "failed") << end.dump();
  EXPECT_NE(end.value("error", "").find("giving up"), std::string::npos) << end.dump();
  EXPECT_NE(end.value("error", "").find("it had made no checkpoint"), std::string::npos) << end.dump();
  EXPECT_FALSE(fs::exists(daemon.job_dir(job) / "checkpoint.qcrl"));
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// The budget the job's record holds in the state directory: lowered while the daemon is down,
// the restarted job resumes at its budget and makes no update.
void set_persisted_budget(const fs::path& state_dir, const std::string& job, std::int64_t max_steps) {
  json record = job_record(state_dir, job);
  record["spec"]["max_steps"] = max_steps;
  write_job_record(state_dir, record);
}

TEST(Daemon, KilledDaemonRestartsAndTheJobResumesFromItsCheckpoint) {
  const fs::path dir = fresh_dir("crash");
  auto daemon = std::make_unique<Daemon>(dir);
  std::string job;
  {
    Connection c(daemon->socket());
    job = submit(c, cartpole_job("async", 120'000));
  }
  ASSERT_TRUE(wait_for_updates(daemon->socket(), job, 4));
  const pid_t runner = job_status(daemon->socket(), job)["runner_pid"];
  daemon->kill9();
  // The job process dies with the daemon (after its final checkpoint).
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (::kill(runner, 0) == 0 && Clock::now() < deadline) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_NE(::kill(runner, 0), 0) << "the job process outlived its daemon";
  const quadcrl::policy::Checkpoint saved = quadcrl::policy::load_checkpoint(daemon->job_dir(job) / "checkpoint.qcrl");
  ASSERT_GT(saved.counters.updates, 0);
  // With no update after the resume, the final checkpoint is the job's shared memory as the
  // resume left it (the runner copies θ, φ and the statistics out of the segment): it must
  // hold the checkpoint's state bit for bit. With updates it could not be told apart from a
  // resume that loaded something else.
  set_persisted_budget(dir / "state", job, saved.counters.env_steps);

  daemon->start();
  const json end = watch_to_end(daemon->socket(), job);
  EXPECT_EQ(end.value("state", ""), "done") << daemon->log();
  EXPECT_EQ(job_status(daemon->socket(), job)["starts"], 2);
  const quadcrl::policy::Checkpoint resumed = quadcrl::policy::load_checkpoint(daemon->job_dir(job) / "checkpoint.qcrl");
  EXPECT_GT(resumed.counters.wall_s, saved.counters.wall_s) << "not written by the resumed job";
  quadcrl::test::expect_same_training_state(resumed, saved);
  EXPECT_EQ(daemon->stop(), 0);
  fs::remove_all(dir);
}

// A small tmpfs mounted on a daemon's state directory, to fill to the last page (root only:
// the tests that use it skip where mount is not permitted).
class SmallDisk {
 public:
  static constexpr const char* kWhyNotMounted = "needs root: it mounts a 4-MiB tmpfs to fill, and mount failed";
  explicit SmallDisk(const fs::path& dir) : dir_(dir) {
    fs::create_directories(dir_);
    mounted_ = std::system(("mount -t tmpfs -o size=4m tmpfs " + dir_.string() + " 2>/dev/null").c_str()) == 0;
  }
  SmallDisk(const SmallDisk&) = delete;
  SmallDisk& operator=(const SmallDisk&) = delete;
  ~SmallDisk() { unmount(); }
  bool mounted() const { return mounted_; }
  void unmount() {
    if (mounted_) std::system(("umount -l " + dir_.string()).c_str());
    mounted_ = false;
  }
  void fill() {  // a short write, then ENOSPC
    const int filler = ::open((dir_ / "filler").c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0600);
    const std::string block(1 << 16, 'x');
    while (::write(filler, block.data(), block.size()) > 0) {
    }
    ::close(filler);
  }
  void free() { fs::remove(dir_ / "filler"); }

 private:
  fs::path dir_;
  bool mounted_ = false;
};

TEST(Daemon, FullDiskFailsTheJobClearlyAndKeepsTheLastCheckpoint) {
  const fs::path dir = fresh_dir("disk");
  SmallDisk disk(dir / "state");
  if (!disk.mounted()) GTEST_SKIP() << SmallDisk::kWhyNotMounted;
  {
    Daemon daemon(dir);
    Connection c(daemon.socket());
    // One checkpoint kept: with more, rotating out the oldest frees the room for the next.
    json spec = cartpole_job("async", 100'000'000);
    spec["keep_checkpoints"] = 1;
    const std::string job = submit(c, spec);
    ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 4));
    disk.fill();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a write begun before the disk filled lands
    const fs::path checkpoint = daemon.job_dir(job) / "checkpoint.qcrl";
    const std::uint32_t before = quadcrl::policy::parameters_crc(quadcrl::policy::load_checkpoint(checkpoint).theta);
    const json end = watch_to_end(daemon.socket(), job);
    EXPECT_EQ(end.value("state", ""), "failed");
    EXPECT_NE(end.value("error", "").find("checkpoint.qcrl"), std::string::npos) << end.dump();
    EXPECT_NE(end.value("error", "").find("No space left on device"), std::string::npos) << end.dump();
    EXPECT_NE(daemon.log().find("No space left on device"), std::string::npos) << daemon.log();
    EXPECT_EQ(quadcrl::policy::parameters_crc(quadcrl::policy::load_checkpoint(checkpoint).theta), before);
    for (const auto& entry : fs::directory_iterator(daemon.job_dir(job)))
      EXPECT_EQ(entry.path().string().find(".tmp."), std::string::npos) << "left behind: " << entry.path();
    EXPECT_EQ(job_status(daemon.socket(), job)["state"], "failed");  // the daemon is still up
    disk.free();  // room to record the failure: a table left unsaved would be an error exit
    EXPECT_EQ(daemon.stop(), 0);
  }
  disk.unmount();
  fs::remove_all(dir);
}

// A job process's failure is its text, any bytes: a demonstration whose second row holds a
// byte that is no UTF-8 fails the job with an error that quotes it. The table still saves,
// with U+FFFD for the byte: the next submit is taken and a stop exits 0.
TEST(Daemon, AFailureTextThatIsNotUtf8IsRecordedAndTheTableStillSaves) {
  const fs::path dir = fresh_dir("not_utf8");
  fs::create_directories(dir);
  const fs::path demo = dir / "bad_demo.csv";
  std::ofstream(demo) << "episode,plane,time_s,ex_m,ey_m,ez_m,roll,pitch,yaw_rate,vertical_speed\n\xff,xy,0,0,0,0,0,0,0,0\n";
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const json spec = {{"task", "hover"},  {"mode", "serial"},           {"policy", "mlp"}, {"batch_steps", 800}, {"envs", 1},
                     {"max_steps", 800}, {"warm_start", demo.string()}};
  const std::string job = submit(c, spec);
  const json end = watch_to_end(daemon.socket(), job);
  ASSERT_EQ(end.value("state", ""), "failed") << end.dump();
  EXPECT_NE(end.value("error", "").find(demo.string()), std::string::npos) << end.dump();
  EXPECT_FALSE(submit(c, cartpole_job("serial", 2000)).empty());
  EXPECT_EQ(daemon.log().find("could not save the job table"), std::string::npos) << daemon.log();
  EXPECT_EQ(daemon.stop(), 0);
  EXPECT_NE(file_text(job_record_file(daemon.state_dir(), job)).find("\xef\xbf\xbd"), std::string::npos)
      << "the record does not hold the byte as U+FFFD";
  fs::remove_all(dir);
}

// A watcher that half-closes after its request (as socat does) is still sent the job's
// events to the end, and then the connection ends.
TEST(Daemon, AWatcherThatHalfClosesIsServedToTheJobsEnd) {
  const fs::path dir = fresh_dir("half_close");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const std::string job = submit(c, cartpole_job("serial", 100'000'000));
  Connection watcher(daemon.socket());
  ASSERT_TRUE(watcher.send_raw(json{{"v", 1}, {"cmd", "watch"}, {"job", job}}.dump() + "\n"));
  watcher.half_close();
  int progress = 0;
  for (json event = watcher.reply(30); !event.is_null() && progress < 3; event = watcher.reply(30))
    progress += event.value("event", "") == "progress";
  EXPECT_EQ(progress, 3) << "events stopped after the half-close";
  c.request({{"cmd", "cancel"}, {"job", job}});
  json event = watcher.reply(30);
  while (!event.is_null() && event.value("event", "") != "end") event = watcher.reply(30);
  EXPECT_EQ(state_of(event), "cancelled");
  EXPECT_TRUE(watcher.closed_within(10)) << "the connection stayed open after the job's end";
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// A submit that arrives with the shutdown before it, in one write, is refused: the daemon
// that stops takes no new job, and records none.
TEST(Daemon, ASubmitAfterAShutdownIsRefused) {
  const fs::path dir = fresh_dir("after_shutdown");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  ASSERT_TRUE(c.send_raw(json{{"v", 1}, {"cmd", "shutdown"}}.dump() + "\n" +
                         json{{"v", 1}, {"cmd", "submit"}, {"spec", cartpole_job("serial", 2000)}}.dump() + "\n"));
  EXPECT_TRUE(c.reply(10).value("stopping", false));
  EXPECT_EQ(quadcrl::test::reply_error_code(c.reply(10)), "invalid_state");
  EXPECT_EQ(daemon.wait(), 0);
  EXPECT_TRUE(fs::is_empty(daemon.state_dir() / "jobs") && fs::is_empty(daemon.state_dir() / "records")) << "a job was recorded";
  fs::remove_all(dir);
}

std::vector<std::string> folder_names(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename());
  std::sort(names.begin(), names.end());
  return names;
}

// Kills the daemon and waits for its job process, which checkpoints and stops: the table is
// left saying `running`, as after a crash.
void kill_daemon_and_wait_for_its_job(Daemon& daemon, const std::string& job) {
  const pid_t runner = job_status(daemon.socket(), job)["runner_pid"];
  daemon.kill9();
  ASSERT_TRUE(quadcrl::test::exits_within(runner, 60)) << "the job process outlived its daemon";
}

// Whether `file` comes to hold `text` (within a minute).
bool eventually_contains(const fs::path& file, const std::string& text) {
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  while (file_text(file).find(text) == std::string::npos)
    if (Clock::now() > deadline)
      return false;
    else
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  return true;
}

// A watcher that never reads while its job's progress runs on is closed once 4 MiB of events
// wait for it. The rows the events come from are appended to the job's metrics.csv here, as
// fast as the daemon follows them, beside the job's own.
TEST(Daemon, AWatcherThatNeverReadsIsClosedAtTheOutputLimit) {
  const fs::path dir = fresh_dir("never_reads");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  json spec = cartpole_job("serial", 100'000'000);
  spec["batch_steps"] = 100'000;  // a second or more before its first row
  const std::string job = submit(c, spec);
  Connection watcher(daemon.socket());
  ASSERT_TRUE(watcher.send_raw(json{{"v", 1}, {"cmd", "watch"}, {"job", job}}.dump() + "\n"));
  const fs::path metrics = daemon.job_dir(job) / "metrics.csv";
  std::string rows;
  for (int k = 0; k < 20'000; ++k) rows += "1.5,1000,1,-20.5,0.5,0.01,1.4,30.2,5000\n";
  for (int k = 0; k < 10 && daemon.log().find("dropped a client that reads too slowly") == std::string::npos; ++k) {
    std::ofstream(metrics, std::ios::app) << rows;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  ASSERT_NE(daemon.log().find("dropped a client that reads too slowly"), std::string::npos) << daemon.log();
  EXPECT_TRUE(watcher.hung_up_within(10)) << "a dropped watcher stayed connected";
  c.request({{"cmd", "cancel"}, {"job", job}});
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

bool exited_with_error(int status) { return WIFEXITED(status) && WEXITSTATUS(status) != 0; }

TEST(Daemon, OnAFullDiskStartsServesAndRefusesSubmitsLeavingNothing) {
  const fs::path dir = fresh_dir("full_start");
  SmallDisk disk(dir / "state");
  if (!disk.mounted()) GTEST_SKIP() << SmallDisk::kWhyNotMounted;
  Daemon daemon(dir);
  std::string job;
  {
    Connection c(daemon.socket());
    job = submit(c, cartpole_job("async", 100'000'000));
  }
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 1));
  kill_daemon_and_wait_for_its_job(daemon, job);
  disk.fill();
  daemon.start();  // recovering the running job needs a table save, which fails
  Connection c(daemon.socket());
  const json listed = c.request({{"cmd", "list"}});
  ASSERT_TRUE(listed.is_object() && listed.value("ok", false)) << "not serving on a full disk:\n" << daemon.log();
  EXPECT_EQ(listed["jobs"].size(), 1u) << listed.dump();
  EXPECT_TRUE(c.request({{"cmd", "status"}, {"job", job}}).value("ok", false));
  const json refused = c.request({{"cmd", "submit"}, {"spec", cartpole_job("serial", 4'000)}});
  EXPECT_EQ(refused["error"].value("code", ""), "disk_full") << refused.dump();
  const std::string message = refused["error"].value("message", "");
  EXPECT_NE(message.find((dir / "state").string()), std::string::npos) << message;
  EXPECT_NE(message.find("No space left on device"), std::string::npos) << message;
  EXPECT_EQ(folder_names(dir / "state" / "jobs"), std::vector<std::string>{job});
  disk.free();
  EXPECT_EQ(submit(c, cartpole_job("serial", 4'000)), "job-2");  // the refused submit used no id
  for (const std::string& id : {job, std::string("job-2")}) c.request({{"cmd", "cancel"}, {"job", id}});
  EXPECT_EQ(daemon.stop(), 0);
  disk.unmount();
  fs::remove_all(dir);
}

TEST(Daemon, AJobTableUnsavedAtShutdownIsAnErrorExitAndTheJobResumesAfter) {
  const fs::path dir = fresh_dir("full_stop");
  SmallDisk disk(dir / "state");
  if (!disk.mounted()) GTEST_SKIP() << SmallDisk::kWhyNotMounted;
  Daemon daemon(dir);
  std::string job;
  {
    Connection c(daemon.socket());
    json spec = cartpole_job("async", 100'000'000);
    spec["keep_checkpoints"] = 1;  // no older checkpoint to rotate out and make room
    job = submit(c, spec);
  }
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 2));
  disk.fill();
  // The job's next or last checkpoint fails, and so does the table's save of how it ended.
  EXPECT_TRUE(exited_with_error(daemon.stop())) << daemon.log();
  EXPECT_NE(daemon.log().find("could not save the job table"), std::string::npos) << daemon.log();
  const auto saved = quadcrl::policy::load_checkpoint(daemon.job_dir(job) / "checkpoint.qcrl");
  disk.free();
  daemon.start();
  EXPECT_TRUE(eventually_contains(daemon.job_dir(job) / "log", "resuming from " +
                                                                   (daemon.job_dir(job) / "checkpoint.qcrl").string() + ": " +
                                                                   std::to_string(saved.counters.updates) + " updates"))
      << daemon.log();
  EXPECT_EQ(job_status(daemon.socket(), job)["starts"], 2);
  Connection(daemon.socket()).request({{"cmd", "cancel"}, {"job", job}});
  EXPECT_EQ(daemon.stop(), 0);
  disk.unmount();
  fs::remove_all(dir);
}

// A job whose end the table did not record (its save failed, or the daemon died first) but
// whose folder holds its final checkpoint, its step budget spent, is done: not run again.
TEST(Daemon, AJobThatFinishedIsNotRunAgainWhenItsEndWentUnrecorded) {
  const fs::path dir = fresh_dir("unrecorded_end");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const std::string job = submit(c, cartpole_job("serial", 4'000));
  ASSERT_EQ(watch_to_end(daemon.socket(), job)["state"], "done");
  EXPECT_EQ(daemon.stop(), 0);
  const pid_t gone = ::fork();  // a pid that no process has
  if (gone == 0) ::_exit(0);
  ::waitpid(gone, nullptr, 0);
  json record = job_record(dir / "state", job);
  record["state"] = "running";  // as the record was while the job ran
  record["runner_pid"] = gone;
  record["runner_start_ticks"] = 1;
  write_job_record(dir / "state", record);
  daemon.start();
  const json status = job_status(daemon.socket(), job);
  EXPECT_EQ(status["state"], "done") << status.dump() << daemon.log();
  EXPECT_EQ(status["starts"], 1) << "run again";
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// Dies half-way through writing a job's record (QUADCRL_CRASH_AT=job-table-save, the save of
// the second submit, its folder written aside): the restarted daemon loads the table as it
// was, removes what the unrecorded submit left, and nothing of the dead daemon stays
// (segments, processes).
TEST(Daemon, KilledMidTableSaveRestartsFromTheIntactTable) {
  const fs::path dir = fresh_dir("crash_save");
  const fs::path state = dir / "state";
  std::unique_ptr<Daemon> daemon;
  {  // saves: the first submit, its job's start, then the second submit
    const quadcrl::test::ScopedEnvironment crash("QUADCRL_CRASH_AT", "job-table-save:3");
    daemon = std::make_unique<Daemon>(dir);
  }
  Connection c(daemon->socket());
  const std::string job = submit(c, cartpole_job("async", 100'000'000));
  const pid_t runner = job_status(daemon->socket(), job)["runner_pid"];
  ASSERT_TRUE(c.request({{"cmd", "submit"}, {"spec", cartpole_job("serial", 4'000)}}).is_null()) << "did not die";
  const pid_t crashed = daemon->pid();
  const int status = daemon->wait();
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << daemon->log();
  bool torn = false;
  for (const auto& entry : fs::directory_iterator(state / "records"))
    torn = torn || entry.path().filename().string().starts_with("job-2.json.tmp.");
  EXPECT_TRUE(torn) << "no temporary record left: not killed mid-save";
  ASSERT_TRUE(quadcrl::test::exits_within(runner, 60)) << "the job process outlived its daemon";

  daemon->start();
  Connection after(daemon->socket());
  const json listed = after.request({{"cmd", "list"}});
  ASSERT_EQ(listed["jobs"].size(), 1u) << listed.dump() << daemon->log();
  EXPECT_EQ(listed["jobs"][0]["job"], job);
  EXPECT_EQ(folder_names(state), (std::vector<std::string>{"jobs", "quadcrld.lock", "records"}));
  EXPECT_EQ(folder_names(state / "jobs"), std::vector<std::string>{job});
  EXPECT_EQ(segments_of(crashed), std::vector<std::string>{});
  EXPECT_EQ(submit(after, cartpole_job("serial", 4'000)), "job-2");
  for (const std::string& id : {job, std::string("job-2")}) after.request({{"cmd", "cancel"}, {"job", id}});
  EXPECT_EQ(daemon->stop(), 0);
  fs::remove_all(dir);
}

// A finished job forgotten is gone for good: from the list, its folder, and after a restart;
// its id is not given out again. A job that has not ended is refused.
TEST(Daemon, AForgottenJobIsGoneForGoodAndItsIdIsNotUsedAgain) {
  const fs::path dir = fresh_dir("forget");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const std::string kept = submit(c, cartpole_job("serial", 2'000));
  const std::string job = submit(c, cartpole_job("serial", 2'000));
  ASSERT_EQ(state_of(watch_to_end(daemon.socket(), job)), "done");
  const std::string running = running_job(c, daemon.socket(), cartpole_job("serial", 100'000'000));
  EXPECT_EQ(quadcrl::test::reply_error_code(c.request({{"cmd", "forget"}, {"job", running}})), "invalid_state");
  c.request({{"cmd", "cancel"}, {"job", running}});
  ASSERT_EQ(state_of(watch_to_end(daemon.socket(), running)), "cancelled");
  const json forgotten = c.request({{"cmd", "forget"}, {"job", running}});
  EXPECT_TRUE(forgotten.value("forgotten", false)) << forgotten.dump();
  EXPECT_EQ(c.request({{"cmd", "forget"}, {"job", job}}).value("forgotten", false), true);
  EXPECT_FALSE(fs::exists(daemon.job_dir(running)));
  EXPECT_EQ(quadcrl::test::reply_error_code(c.request({{"cmd", "status"}, {"job", job}})), "not_found");
  EXPECT_EQ(daemon.stop(), 0);
  daemon.start();
  Connection after(daemon.socket());
  const json listed = after.request({{"cmd", "list"}});
  ASSERT_EQ(listed["jobs"].size(), 1u) << listed.dump();
  EXPECT_EQ(listed["jobs"][0]["job"], kept);
  EXPECT_EQ(submit(after, cartpole_job("serial", 2'000)), "job-4") << "the forgotten job-3's id was used again";
  EXPECT_EQ(daemon.stop(), 0);
  EXPECT_EQ(quadcrl::test::table_disagreements(daemon.state_dir()), std::vector<std::string>{});
  fs::remove_all(dir);
}

// The table of a daemon before one record per job (STATE/jobs.json) is moved into the job
// folders at the first start: every job and its state kept, ids going on from its next_id.
TEST(Daemon, AJobTableOfAnOlderDaemonIsMovedIntoTheJobFolders) {
  const fs::path dir = fresh_dir("migrate");
  fs::create_directories(dir / "state" / "jobs" / "job-3");
  const json spec = quadcrl::workers::to_json(quadcrl::workers::job_spec_from_json(cartpole_job("serial", 2'000)));
  std::ofstream(dir / "state" / "jobs.json")
      << json{{"version", 1},
              {"next_id", 7},
              {"jobs",
               {{{"id", "job-3"}, {"spec", spec}, {"state", "done"}, {"updates", 5}},
                {{"id", "job-6"}, {"spec", spec}, {"state", "failed"}, {"error", "it broke"}}}}}
             .dump();
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const json listed = c.request({{"cmd", "list"}});
  ASSERT_EQ(listed["jobs"].size(), 2u) << listed.dump() << daemon.log();
  EXPECT_EQ(listed["jobs"][0]["job"], "job-3");
  EXPECT_EQ(listed["jobs"][0]["updates"], 5);
  EXPECT_EQ(listed["jobs"][1]["error"], "it broke");
  EXPECT_FALSE(fs::exists(dir / "state" / "jobs.json"));
  EXPECT_EQ(submit(c, cartpole_job("serial", 2'000)), "job-7");
  EXPECT_EQ(daemon.stop(), 0);
  EXPECT_EQ(quadcrl::test::table_disagreements(daemon.state_dir()), std::vector<std::string>{});
  fs::remove_all(dir);
}

// The disk as a daemon that died between a job's record and its folder's rename leaves it: a
// submit's folder still aside (its record written), a forget's folder aside (its record not
// yet removed). The next start gives each folder its name back: the jobs and their
// checkpoints are there.
TEST(Daemon, AFolderLeftAsideWithItsRecordTakesItsNameAgain) {
  const fs::path dir = fresh_dir("aside");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  const std::string submitted = submit(c, cartpole_job("serial", 2'000)), forgotten = submit(c, cartpole_job("serial", 2'000));
  for (const std::string& job : {submitted, forgotten}) ASSERT_EQ(state_of(watch_to_end(daemon.socket(), job)), "done");
  EXPECT_EQ(daemon.stop(), 0);
  fs::rename(daemon.job_dir(submitted), dir / "state" / "jobs" / (".submit-" + submitted));
  fs::rename(daemon.job_dir(forgotten), dir / "state" / "jobs" / (".forget-" + forgotten));
  daemon.start();
  for (const std::string& job : {submitted, forgotten}) {
    EXPECT_EQ(job_status(daemon.socket(), job).value("state", ""), "done") << job << daemon.log();
    EXPECT_TRUE(fs::exists(daemon.job_dir(job) / "checkpoint.qcrl")) << job << ": its folder was not named again";
  }
  EXPECT_EQ(quadcrl::test::table_disagreements(daemon.state_dir()), std::vector<std::string>{});
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// A damaged record stops the daemon before it serves, naming the file: no job is lost to it.
TEST(Daemon, ADamagedJobRecordIsNamedAndNothingStarts) {
  const fs::path dir = fresh_dir("damaged_record");
  {
    Daemon daemon(dir);
    Connection c(daemon.socket());
    ASSERT_EQ(state_of(watch_to_end(daemon.socket(), submit(c, cartpole_job("serial", 2'000)))), "done");
    EXPECT_EQ(daemon.stop(), 0);
  }
  const fs::path record = quadcrl::test::job_record_file(dir / "state", "job-1");
  std::ofstream(record) << "{\"id\": \"job-1\", \"spe";
  quadcrl::test::Process daemon;
  daemon.start({kQuadcrld, "--socket", (dir / "sock").string(), "--state-dir", (dir / "state").string()}, dir / "log");
  ASSERT_TRUE(quadcrl::test::exits_within(daemon.pid(), 20)) << "it serves: " << file_text(dir / "log");
  const int status = daemon.wait();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status;
  EXPECT_NE(file_text(dir / "log").find("job record " + record.string() + " is damaged"), std::string::npos)
      << file_text(dir / "log");
  EXPECT_FALSE(fs::exists(dir / "sock"));
  fs::remove_all(dir);
}

TEST(Daemon, SigtermCheckpointsRunningJobsThatResumeAtTheNextStart) {
  const fs::path dir = fresh_dir("term");
  Daemon daemon(dir);
  std::string job;
  {
    Connection c(daemon.socket());
    job = submit(c, cartpole_job("sync", 120'000));
  }
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 2));
  const pid_t stopped = daemon.pid();
  EXPECT_EQ(daemon.stop(), 0);
  const json record = job_record(dir / "state", job);
  EXPECT_EQ(record["state"], "queued") << record.dump();
  EXPECT_EQ(segments_of(stopped), std::vector<std::string>{});
  const auto saved = quadcrl::policy::load_checkpoint(daemon.job_dir(job) / "checkpoint.qcrl");
  EXPECT_GE(saved.counters.updates, 2);
  daemon.start();
  EXPECT_EQ(watch_to_end(daemon.socket(), job)["state"], "done") << daemon.log();
  EXPECT_EQ(job_status(daemon.socket(), job)["starts"], 2);
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// A kill -9 of the job process: the daemon reaps it, fails the job (as it does for any job
// process that dies: its workers' last published state cannot be trusted) and removes the
// segment the process could not; its workers die with it.
TEST(Daemon, AKilledJobProcessLeavesNoSegmentAndNoWorkerBehind) {
  const fs::path dir = fresh_dir("killed_runner");
  Daemon daemon(dir);
  Connection c(daemon.socket());
  json spec = cartpole_job("async", 100'000'000);
  spec["max_respawns"] = 0;  // the kill ends the job: its end is what is watched for
  const std::string job = submit(c, spec);
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 1));  // the workers attached to its segment
  ASSERT_EQ(segments_of(daemon.pid()).size(), 1u);
  const pid_t runner = job_status(daemon.socket(), job)["runner_pid"];
  const std::vector<pid_t> workers = children_of(runner);
  ASSERT_EQ(workers.size(), 2u);
  ASSERT_EQ(::kill(runner, SIGKILL), 0);
  const json end = watch_to_end(daemon.socket(), job);
  EXPECT_EQ(end.value("state", ""), "failed") << end.dump();
  EXPECT_NE(end.value("error", "").find("killed by signal 9"), std::string::npos) << end.dump();
  EXPECT_EQ(segments_of(daemon.pid()), std::vector<std::string>{}) << daemon.log();
  for (const pid_t worker : workers)
    EXPECT_TRUE(quadcrl::test::exits_within(worker, 10)) << "worker " << worker << " outlived its job process";
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// The daemon killed with its job process (stopped first, so that it cannot reap it): the next
// daemon on its state directory removes the segment left; another live daemon's stays.
TEST(Daemon, StartRemovesTheSegmentsOfDeadDaemonsOnly) {
  const fs::path dir = fresh_dir("dead_daemon"), other_dir = fresh_dir("live_daemon");
  Daemon other(other_dir);
  Connection co(other.socket());
  const std::string other_job = submit(co, cartpole_job("async", 100'000'000));
  ASSERT_TRUE(wait_for_updates(other.socket(), other_job, 1));
  const std::vector<std::string> other_segments = segments_of(other.pid());
  ASSERT_EQ(other_segments.size(), 1u);

  Daemon daemon(dir);
  std::string job;
  {
    Connection c(daemon.socket());
    job = submit(c, cartpole_job("async", 100'000'000));
  }
  ASSERT_TRUE(wait_for_updates(daemon.socket(), job, 1));
  const pid_t runner = job_status(daemon.socket(), job)["runner_pid"];
  const pid_t dead = daemon.pid();
  const std::vector<std::string> left = segments_of(dead);
  ASSERT_EQ(left.size(), 1u);
  daemon.signal(SIGSTOP);
  ASSERT_EQ(::kill(runner, SIGKILL), 0);
  daemon.kill9();
  ASSERT_TRUE(quadcrl::test::exits_within(runner, 10));
  ASSERT_EQ(segments_of(dead), left);

  daemon.start();
  EXPECT_EQ(segments_of(dead), std::vector<std::string>{}) << daemon.log();
  EXPECT_EQ(segments_of(other.pid()), other_segments);
  Connection(daemon.socket()).request({{"cmd", "cancel"}, {"job", job}});
  co.request({{"cmd", "cancel"}, {"job", other_job}});
  EXPECT_EQ(daemon.stop(), 0);
  EXPECT_EQ(other.stop(), 0);
  fs::remove_all(dir);
  fs::remove_all(other_dir);
}

TEST(Daemon, CutsOffExcessIdleAndSlowClients) {
  const fs::path dir = fresh_dir("limits");
  Daemon daemon(dir, {"--max-clients", "3", "--idle-timeout", "1"});
  std::vector<std::unique_ptr<Connection>> idle;
  for (int k = 0; k < 3; ++k) {
    idle.push_back(std::make_unique<Connection>(daemon.socket()));
    ASSERT_TRUE(idle.back()->request({{"cmd", "list"}}).value("ok", false));
  }
  Connection excess(daemon.socket());
  EXPECT_EQ(excess.reply(5)["error"]["code"], "busy");
  EXPECT_TRUE(excess.reply(2).is_null());  // and closed
  std::this_thread::sleep_for(std::chrono::milliseconds(1800));
  for (auto& c : idle) EXPECT_TRUE(c->reply(2).is_null()) << "an idle client was not closed";
  {  // a client that sends requests but never reads its replies
    Connection slow(daemon.socket());
    std::string burst;
    for (int k = 0; k < 2000; ++k)
      burst += R"({"v":1,"cmd":"status","job":"job-999999999999999999999"})"
               "\n";
    for (int k = 0; k < 40 && slow.send_raw(burst); ++k) {
    }
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    while (daemon.log().find("reads too slowly") == std::string::npos && Clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_NE(daemon.log().find("dropped a client that reads too slowly"), std::string::npos) << daemon.log();
  Connection after(daemon.socket());
  EXPECT_TRUE(after.request({{"cmd", "list"}}).value("ok", false));
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

TEST(Daemon, SighupReloadsTheConfigFile) {
  const fs::path dir = fresh_dir("hup");
  fs::create_directories(dir);
  std::ofstream(dir / "quadcrld.conf") << "max-jobs = 1\n";
  Daemon daemon(dir, {"--config", (dir / "quadcrld.conf").string()});
  Connection c(daemon.socket());
  const std::string first = submit(c, cartpole_job("serial", 100'000'000));
  const std::string second = submit(c, cartpole_job("serial", 100'000'000));
  EXPECT_EQ(job_status(daemon.socket(), second)["state"], "queued");
  std::ofstream(dir / "quadcrld.conf") << "max-jobs = 2\n";
  daemon.signal(SIGHUP);
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  while (job_status(daemon.socket(), second)["state"] != "running" && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(job_status(daemon.socket(), second)["state"], "running") << daemon.log();
  EXPECT_NE(daemon.log().find("configuration reloaded"), std::string::npos);
  for (const std::string& job : {first, second}) c.request({{"cmd", "cancel"}, {"job", job}});
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// A job queued under a larger --max-workers than the daemon has after a restart would never
// start: it fails, saying why, and the jobs queued behind it start when there is room.
TEST(Daemon, AQueuedJobThatNoLongerFitsFailsAndTheQueueMovesOn) {
  const fs::path dir = fresh_dir("no_longer_fits");
  std::string running, big, small;
  {
    Daemon daemon(dir, {"--max-jobs", "1"});
    Connection c(daemon.socket());
    running = submit(c, cartpole_job("serial", 100'000'000));
    big = submit(c, cartpole_job("async", 100'000'000));  // 2 workers
    small = submit(c, cartpole_job("serial", 100'000'000));
    EXPECT_EQ(daemon.stop(), 0);  // all three queued again
  }
  Daemon daemon(dir, {"--max-jobs", "2", "--max-workers", "1"});
  const json refused = job_status(daemon.socket(), big);
  EXPECT_EQ(refused["state"], "failed") << refused.dump();
  EXPECT_NE(refused.value("error", "").find("more than this daemon's 1"), std::string::npos) << refused.dump();
  Connection c(daemon.socket());
  c.request({{"cmd", "cancel"}, {"job", running}});
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (job_status(daemon.socket(), small)["state"] != "running" && Clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(job_status(daemon.socket(), small)["state"], "running") << daemon.log();
  c.request({{"cmd", "cancel"}, {"job", small}});
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

TEST(Daemon, SubmittedJobTrainsExactlyAsTrainDoes) {
  const fs::path dir = fresh_dir("same");
  Daemon daemon(dir);
  json spec = cartpole_job("serial", 12'000);
  spec["seed"] = 3;
  Connection c(daemon.socket());
  const std::string job = submit(c, spec);
  ASSERT_EQ(watch_to_end(daemon.socket(), job)["state"], "done");
  const std::string train = std::string(QUADCRL_BINARY_DIR) +
                            "/bin/quadcrl train --task cartpole --mode serial --policy mlp "
                            "--batch-steps 2000 --max-steps 12000 --checkpoint-every 2 --seed 3 --out " +
                            (dir / "train").string() + " > /dev/null 2>&1";
  ASSERT_EQ(std::system(train.c_str()), 0);
  // Identical but for the wall-clock columns (wall_s, steps_per_s): serial training is
  // deterministic for a seed.
  auto learning_columns = [](const fs::path& csv) {
    std::vector<std::string> rows;
    std::istringstream in(file_text(csv));
    for (std::string line; std::getline(in, line);)
      rows.push_back(line.substr(line.find(',') + 1, line.rfind(',') - line.find(',')));
    return rows;
  };
  const auto daemon_rows = learning_columns(daemon.job_dir(job) / "metrics.csv");
  EXPECT_GE(daemon_rows.size(), 4u);
  EXPECT_EQ(daemon_rows, learning_columns(dir / "train" / "metrics.csv"));
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

TEST(Daemon, TakesASocketFromSystemdAndNotifiesIt) {
  if (!QUADCRL_WITH_SYSTEMD) GTEST_SKIP() << "built without systemd (QUADCRL_SYSTEMD=OFF): no socket activation";
  const fs::path dir = fresh_dir("systemd");
  fs::create_directories(dir);
  const std::string socket_path = (dir / "activated.sock").string(), notify_path = (dir / "notify").string();
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  socket_path.copy(a.sun_path, sizeof a.sun_path - 1);
  const int listener = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_EQ(::bind(listener, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(listener, 8), 0);
  sockaddr_un n{};
  n.sun_family = AF_UNIX;
  notify_path.copy(n.sun_path, sizeof n.sun_path - 1);
  const int notify = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_EQ(::bind(notify, reinterpret_cast<sockaddr*>(&n), sizeof n), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(listener, 3);
    ::setenv("LISTEN_FDS", "1", 1);
    ::setenv("LISTEN_PID", std::to_string(::getpid()).c_str(), 1);
    ::setenv("NOTIFY_SOCKET", notify_path.c_str(), 1);
    std::freopen((dir / "daemon.log").c_str(), "a", stderr);
    ::execl(kQuadcrld.c_str(), kQuadcrld.c_str(), "--state-dir", (dir / "state").c_str(), "--socket",
            (dir / "unused.sock").c_str(), nullptr);
    ::_exit(127);
  }
  ::close(listener);
  auto next_notification = [&] {
    pollfd p{notify, POLLIN, 0};
    if (::poll(&p, 1, 20'000) <= 0) return std::string();
    char message[512];
    const ssize_t size = ::recv(notify, message, sizeof message, 0);
    return std::string(message, static_cast<std::size_t>(std::max<ssize_t>(size, 0)));
  };
  EXPECT_NE(next_notification().find("READY=1"), std::string::npos);
  Connection c(socket_path);
  EXPECT_TRUE(c.request({{"cmd", "list"}}).value("ok", false));
  EXPECT_FALSE(fs::exists(dir / "unused.sock"));
  ::kill(pid, SIGTERM);
  EXPECT_NE(next_notification().find("STOPPING=1"), std::string::npos);
  int status = 0;
  ::waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << file_text(dir / "daemon.log");
  ::close(notify);
  fs::remove_all(dir);
}

// Under systemd (INVOCATION_ID set) a file under /tmp or /home that looks missing is said to
// be hidden by the unit's sandbox; outside systemd nothing is said of it.
TEST(Daemon, AMissingFileUnderTmpNamesTheUnitsSandboxUnderSystemd) {
  const fs::path dir = fresh_dir("sandbox_hint");
  const auto refusal = [&](const fs::path& state) {
    Daemon daemon(state);
    Connection c(daemon.socket());
    json spec = cartpole_job("serial", 1000);
    spec["resume"] = "/tmp/quadcrl-no-such-checkpoint.qcrl";
    const json r = c.request({{"cmd", "submit"}, {"spec", spec}});
    EXPECT_EQ(daemon.stop(), 0);
    return quadcrl::test::reply_error_message(r);
  };
  EXPECT_EQ(refusal(dir / "plain").find("PrivateTmp"), std::string::npos);
  const quadcrl::test::ScopedEnvironment systemd("INVOCATION_ID", "0123456789abcdef");
  const std::string told = refusal(dir / "service");
  EXPECT_NE(told.find("cannot read /tmp/quadcrl-no-such-checkpoint.qcrl"), std::string::npos) << told;
  EXPECT_NE(told.find("(PrivateTmp=, ProtectHome=) hides /tmp from it"), std::string::npos) << told;
  fs::remove_all(dir);
}

TEST(Daemon, RefusesAClientOfAnotherUser) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root: the daemon switches to another uid";
  const fs::path dir = fresh_dir("uid");
  Daemon daemon(dir);
  ::chmod(daemon.socket().c_str(), 0666);  // let the stranger reach the credentials check
  ::chmod(dir.c_str(), 0755);
  const pid_t child = ::fork();
  if (child == 0) {
    if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(3);
    Connection c(daemon.socket());
    const json r = c.reply(10);
    ::_exit(!r.is_null() && r["error"]["code"] == "forbidden" && c.reply(2).is_null() ? 0 : 1);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << daemon.log();
  EXPECT_NE(daemon.log().find("refused a client of uid 65534"), std::string::npos);
  EXPECT_EQ(daemon.stop(), 0);
  fs::remove_all(dir);
}

// The configurations the units read (installed to /etc/quadcrl) start their daemons as they
// are; an option misspelt in one is named, and the daemon does not start.
TEST(Daemon, TheShippedConfigurationsStartTheirDaemons) {
  const fs::path dir = fresh_dir("shipped_configs"), source = fs::path(QUADCRL_SOURCE_DIR) / "daemon";
  Daemon quadcrld(dir / "quadcrld", {"--config", (source / "quadcrld" / "quadcrld.conf").string()});
  quadcrl::test::Soiamd soiamd(dir / "soiamd", {"--config", (source / "soiamd" / "soiamd.conf").string()});
  Connection to_quadcrld(quadcrld.socket()), to_soiamd(soiamd.socket());
  EXPECT_TRUE(to_quadcrld.request({{"cmd", "list"}}).value("ok", false)) << quadcrld.log();
  EXPECT_TRUE(to_soiamd.request({{"cmd", "stats"}}).value("ok", false)) << soiamd.log();
  EXPECT_EQ(quadcrld.stop(), 0);
  EXPECT_EQ(soiamd.stop(), 0);
  std::ofstream(dir / "misspelt.conf") << "log-levle = debug\n";
  for (const std::string& program :
       {"quadcrld --state-dir " + (dir / "state").string(), "soiamd --memory " + (dir / "m.soim").string()}) {
    // Bounded: a daemon that started serves until it is killed.
    const std::string command = "timeout 20 " + std::string(QUADCRL_BINARY_DIR) + "/bin/" + program + " --config " +
                                (dir / "misspelt.conf").string() + " --socket " + (dir / "x.sock").string() + " > " +
                                (dir / "out").string() + " 2>&1";
    const int status = std::system(command.c_str());
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 2) << program << ": " << status;
    EXPECT_NE(file_text(dir / "out").find("log-levle"), std::string::npos) << program << ": " << file_text(dir / "out");
  }
  fs::remove_all(dir);
}

TEST(Daemon, SystemdUnitsVerify) {
  if (!QUADCRL_WITH_SYSTEMD) GTEST_SKIP() << "built without systemd (QUADCRL_SYSTEMD=OFF): no units";
  if (!fs::exists("/usr/bin/systemd-analyze")) GTEST_SKIP() << "no systemd-analyze here";
  const fs::path dir = fresh_dir("units");
  fs::create_directories(dir);
  const fs::path source = fs::path(QUADCRL_SOURCE_DIR) / "daemon" / "systemd";
  for (const std::string daemon : {"quadcrld", "soiamd"}) {
    std::string service = file_text(source / (daemon + ".service"));
    const std::string installed = "/usr/local/bin/" + daemon;
    service.replace(service.find(installed), installed.size(), std::string(QUADCRL_BINARY_DIR) + "/bin/" + daemon);
    std::ofstream(dir / (daemon + ".service")) << service;
    fs::copy_file(source / (daemon + ".socket"), dir / (daemon + ".socket"));
    // --man=no: the units name the man pages, which only an installation puts in place.
    const std::string command = "systemd-analyze verify --man=no " + (dir / (daemon + ".service")).string() + " " +
                                (dir / (daemon + ".socket")).string() + " > " + (dir / "out").string() + " 2>&1";
    EXPECT_EQ(std::system(command.c_str()), 0) << daemon << ": " << file_text(dir / "out");
  }
  fs::remove_all(dir);
}

}  // namespace
