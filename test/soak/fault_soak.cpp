// scripts/fault-soak's engine: one quadcrld on a private state directory, training short
// jobs, while each round, at a random moment, does one of these, chosen at random: kill -9s
// one of its processes — the daemon, a job process or a worker; starts a second quadcrld on
// the same state directory (it must refuse, the first's job running on); cancels the running
// job and kill -9s the daemon before the job has stopped (it must end cancelled); forgets a
// finished job and kill -9s the daemon (it must stay gone). After every round it checks the
// promises of docs/reliability.md (test/daemon/promises.hpp): every checkpoint intact and
// never going back, the job table agreeing with the job folders, no forgotten job back, no
// segment or process of a dead daemon left; at the end every job done with its whole budget
// (those cancelled, cancelled) and nothing outliving the daemon.
// Prints one line per round and a summary table (Markdown), also written to --out.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "test/daemon/daemons.hpp"
#include "test/daemon/promises.hpp"

namespace quadcrl::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr std::int64_t kJobBudget = 400'000;  // 200 updates of 2,000 steps: a job lives through several rounds

struct Tally {
  int rounds = 0;
  int violations = 0;
};

class Soak {
 public:
  Soak(const fs::path& dir, unsigned seed) : dir_(dir), random_(seed), marker_("QUADCRL_SOAK=" + dir.string()) {
    ::setenv("QUADCRL_SOAK", dir.c_str(), 1);  // inherited by every process of the daemon: finds leaks
    daemon_ = std::make_unique<Quadcrld>(dir_);
    daemons_.push_back(daemon_->pid());
  }

  void round(int number) {
    ensure_a_job_runs();
    std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(100, 1500)(random_)));
    const std::string victim = kill_one();
    const std::vector<std::string> broken = check();
    Tally& t = tallies_[victim];
    ++t.rounds;
    t.violations += static_cast<int>(broken.size());
    std::printf("round %3d  %-15s  %s\n", number, victim.c_str(), broken.empty() ? "ok" : "VIOLATED:");
    for (const std::string& b : broken) std::printf("           %s\n", b.c_str());
    std::fflush(stdout);
    for (const std::string& b : broken) problems_.push_back("round " + std::to_string(number) + ": " + b);
  }

  // Lets every job run to its end, stops the daemon and checks what must hold at the end.
  void finish() {
    for (const json& record : list_jobs(daemon_->socket())) {
      const std::string id = record["job"];
      const json end = watch_to_end(daemon_->socket(), id);
      ++jobs_[end.value("state", "lost")];
      const std::string expected = cancelled_.count(id) ? "cancelled" : "done";
      if (end.value("state", "") != expected) problems_.push_back("job " + id + " ended " + end.dump() + ", not " + expected);
      add(checkpoint_problems(daemon_->job_dir(id), seen_updates_[id]));
      const json status = job_status(daemon_->socket(), id);
      starts_ += status.value("starts", 0);
      if (expected == "done" && status.value("env_steps", 0) < kJobBudget)
        problems_.push_back("job " + id + " stopped short of its budget: " + status.dump());
    }
    add(table_disagreements(daemon_->state_dir()));
    const int status = daemon_->stop();
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) problems_.push_back("the daemon's shutdown failed: " + daemon_->log());
    add(settled([&] { return leaked_processes(marker_); }));
    add(leaked_segments(daemons_));
  }

  std::string summary(int rounds, double seconds) const {
    std::ostringstream out;
    out << "| fault | rounds | violations |\n|---|---|---|\n";
    for (const auto& [victim, t] : tallies_) out << "| " << victim << " | " << t.rounds << " | " << t.violations << " |\n";
    out << "\n" << rounds << " rounds in " << static_cast<int>(seconds) << " s; " << submitted_ << " jobs submitted, ";
    for (const auto& [state, n] : jobs_) out << n << " " << state << ", ";
    out << forgotten_.size() << " forgotten; " << starts_ << " job process starts; " << daemons_.size() << " daemon starts.\n";
    out << (problems_.empty() ? "Nothing lost, nothing leaked.\n" : std::to_string(problems_.size()) + " promises broken:\n");
    for (const std::string& p : problems_) out << "- " << p << "\n";
    return out.str();
  }
  bool clean() const { return problems_.empty(); }

 private:
  void ensure_a_job_runs() {
    for (const json& record : list_jobs(daemon_->socket()))
      if (record["state"] == "queued" || record["state"] == "running") return;
    Connection c(daemon_->socket());
    const std::string mode = submitted_ % 2 == 0 ? "async" : "sync";
    if (!submit(c, cartpole_job(mode, kJobBudget)).empty()) ++submitted_;
  }

  // The pid of the running job's process, waiting up to 5 s for a queued job to start.
  std::vector<pid_t> job_processes() {
    for (const auto deadline = Clock::now() + std::chrono::seconds(5); Clock::now() < deadline;
         std::this_thread::sleep_for(std::chrono::milliseconds(50))) {
      bool waiting = false;
      for (const json& record : list_jobs(daemon_->socket())) {
        const pid_t runner = job_status(daemon_->socket(), record["job"]).value("runner_pid", 0);
        if (runner > 0) return {runner};
        waiting = waiting || record["state"] == "queued";
      }
      if (!waiting) break;
    }
    return {};
  }

  std::string kill_one() {
    const std::vector<pid_t> runner = job_processes();
    const std::vector<pid_t> workers = runner.empty() ? std::vector<pid_t>{} : children_of(runner[0]);
    const int pick = std::uniform_int_distribution<int>(0, 5)(random_);
    if (pick == 1 && !runner.empty()) {
      ::kill(runner[0], SIGKILL);
      return "job process";
    }
    if (pick == 2 && !workers.empty()) {
      ::kill(workers[std::uniform_int_distribution<std::size_t>(0, workers.size() - 1)(random_)], SIGKILL);
      return "worker";
    }
    if (pick == 3) return second_daemon();
    if (pick == 4 && answered(job_in("running"), "cancel", cancelled_)) return restart_killed("cancel, daemon");
    if (pick == 5 && answered(job_in("done"), "forget", forgotten_)) return restart_killed("forget, daemon");
    return restart_killed("daemon");
  }

  std::string restart_killed(const std::string& victim) {
    daemon_->kill9();
    daemon_->start();
    daemons_.push_back(daemon_->pid());
    return victim;
  }

  // A job of the table in `state`, if there is one.
  std::string job_in(const std::string& state) {
    for (const json& record : list_jobs(daemon_->socket()))
      if (record["state"] == state && !forgotten_.count(record["job"])) return record["job"];
    return "";
  }

  // Sends `command` for `job`; an answer that says it was done puts the job in `done`.
  bool answered(const std::string& job, const std::string& command, std::set<std::string>& done) {
    if (job.empty()) return false;
    Connection c(daemon_->socket());
    if (!c.request({{"cmd", command}, {"job", job}}).value("ok", false)) return false;
    done.insert(job);
    return true;
  }

  // A second daemon on the state directory must exit 1 naming the first; the first's job
  // process runs on (unless its job ends meanwhile).
  std::string second_daemon() {
    const std::string job = job_in("running");
    const pid_t runner = job.empty() ? 0 : job_status(daemon_->socket(), job).value("runner_pid", 0);
    Process second;
    second.start({kQuadcrld, "--socket", (dir_ / "second.sock").string(), "--state-dir", daemon_->state_dir().string()},
                 dir_ / "second.log");
    if (!exits_within(second.pid(), 10)) {
      second.kill9();
      second_daemon_problems_.push_back("a second daemon served on the state directory");
    }
    const int status = second.wait();
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 1 ||
        file_text(dir_ / "second.log").find("in use by pid " + std::to_string(daemon_->pid())) == std::string::npos)
      second_daemon_problems_.push_back("a second daemon ended with status " + std::to_string(status) + ": " +
                                        file_text(dir_ / "second.log"));
    if (runner > 0 && ::kill(runner, 0) != 0 && job_status(daemon_->socket(), job).value("state", "") != "done")
      second_daemon_problems_.push_back("the first daemon's job process " + std::to_string(runner) + " of " + job + " died");
    return "second daemon";
  }

  std::vector<std::string> check() {
    std::vector<std::string> broken = table_disagreements(daemon_->state_dir());
    broken.insert(broken.end(), second_daemon_problems_.begin(), second_daemon_problems_.end());
    second_daemon_problems_.clear();
    for (const std::string& id : forgotten_)
      if (fs::exists(daemon_->job_dir(id)) || !job_status(daemon_->socket(), id).is_null())
        broken.push_back("the forgotten job " + id + " is back");
    if (fs::exists(daemon_->state_dir() / "jobs"))
      for (const auto& entry : fs::directory_iterator(daemon_->state_dir() / "jobs")) {
        const std::string id = entry.path().filename();
        if (!fs::exists(entry.path() / "checkpoint.qcrl") && !seen_updates_.count(id)) continue;  // none written yet
        std::int64_t updates = 0;
        for (const std::string& p : checkpoint_problems(entry.path(), seen_updates_[id], &updates)) broken.push_back(p);
        seen_updates_[id] = std::max(seen_updates_[id], updates);
      }
    const std::vector<pid_t> dead(daemons_.begin(), daemons_.end() - 1);
    for (const std::string& s : settled([&] { return leaked_segments(dead); })) broken.push_back(s);
    for (const std::string& p : settled([&] { return strays(); })) broken.push_back(p);
    return broken;
  }

  // Processes of the soak that are neither the live daemon nor one of its descendants.
  std::vector<std::string> strays() const {
    std::vector<pid_t> family = {daemon_->pid()};
    for (std::size_t k = 0; k < family.size(); ++k)
      for (pid_t child : children_of(family[k])) family.push_back(child);
    return strangers(processes_carrying(marker_), family);
  }

  // What `look` still finds after up to 20 s (a dead daemon's job process checkpoints before it exits).
  template <class Look>
  static std::vector<std::string> settled(Look look) {
    const auto deadline = Clock::now() + std::chrono::seconds(20);
    std::vector<std::string> found = look();
    while (!found.empty() && Clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      found = look();
    }
    return found;
  }

  void add(const std::vector<std::string>& broken) { problems_.insert(problems_.end(), broken.begin(), broken.end()); }

  fs::path dir_;
  std::mt19937 random_;
  std::string marker_;
  std::unique_ptr<Quadcrld> daemon_;
  std::vector<pid_t> daemons_;
  std::map<std::string, Tally> tallies_;
  std::map<std::string, std::int64_t> seen_updates_;
  std::map<std::string, int> jobs_;
  std::set<std::string> cancelled_, forgotten_;  // as the daemon answered
  std::vector<std::string> problems_, second_daemon_problems_;
  int submitted_ = 0, starts_ = 0;
};

}  // namespace
}  // namespace quadcrl::test

int main(int argc, char** argv) {
  CLI::App app("fault_soak: kill -9 quadcrld's processes at random and check that nothing is lost or leaked");
  int rounds = 100;
  unsigned seed = 1;
  std::string out = "fault-soak.md";
  app.add_option("--rounds", rounds, "Rounds, one kill each")->check(CLI::PositiveNumber);
  app.add_option("--seed", seed, "Random seed of the victims and moments");
  app.add_option("--out", out, "Where the summary table is written (Markdown)");
  CLI11_PARSE(app, argc, argv);
  const auto dir = quadcrl::test::fresh_dir("quadcrl_fault_soak");
  const auto start = std::chrono::steady_clock::now();
  quadcrl::test::Soak soak(dir, seed);
  for (int r = 1; r <= rounds; ++r) soak.round(r);
  soak.finish();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string summary = soak.summary(rounds, seconds);
  std::cout << "\n" << summary;
  std::ofstream(out) << summary;
  if (soak.clean()) std::filesystem::remove_all(dir);
  return soak.clean() ? 0 : 1;
}
