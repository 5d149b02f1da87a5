// The two daemons as the end-to-end tests start them — on a private socket and state — and
// what the quadcrld tests ask of a job: submit it, wait for its updates, watch it to its end.
#pragma once

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "test/daemon/process_helpers.hpp"

namespace quadcrl::test {

inline const std::string kQuadcrld = std::string(QUADCRL_BINARY_DIR) + "/bin/quadcrld";
inline const std::string kSoiamd = std::string(QUADCRL_BINARY_DIR) + "/bin/soiamd";

// quadcrld on `dir`/sock with its state in `dir`/state and its log in `dir`/daemon.log.
class Quadcrld : public Process {
 public:
  explicit Quadcrld(const std::filesystem::path& dir, std::vector<std::string> options = {})
      : dir_(dir), options_(std::move(options)) {
    start();
  }

  void start() {
    std::filesystem::create_directories(dir_);
    std::vector<std::string> args = {kQuadcrld, "--socket", socket(), "--state-dir", state_dir().string()};
    if (std::find(options_.begin(), options_.end(), "--max-workers") == options_.end())
      args.insert(args.end(), {"--max-workers", "4"});
    args.insert(args.end(), options_.begin(), options_.end());
    Process::start(args, dir_ / "daemon.log");
    wait_for_answer(socket(), 20);
  }
  std::string socket() const { return (dir_ / "sock").string(); }
  std::filesystem::path state_dir() const { return dir_ / "state"; }
  std::filesystem::path job_dir(const std::string& job) const { return state_dir() / "jobs" / job; }
  std::string log() const { return file_text(dir_ / "daemon.log"); }

 private:
  std::filesystem::path dir_;
  std::vector<std::string> options_;
};

// soiamd on `dir`/sock with its memory in `memory` (default `dir`/memory.soim), saving only
// when asked.
class Soiamd : public Process {
 public:
  explicit Soiamd(const std::filesystem::path& dir, std::vector<std::string> options = {},
                  const std::filesystem::path& memory = {})
      : dir_(dir), memory_(memory.empty() ? dir / "memory.soim" : memory), options_(std::move(options)) {
    std::filesystem::create_directories(dir_);
    start();
  }

  void start() {
    std::vector<std::string> args = {kSoiamd, "--socket", socket(), "--memory", memory().string(), "--save-every", "0"};
    args.insert(args.end(), options_.begin(), options_.end());
    Process::start(args, dir_ / "soiamd.log");
    wait_for_answer(socket(), 10);
  }
  std::string socket() const { return (dir_ / "sock").string(); }
  std::filesystem::path memory() const { return memory_; }
  std::string log() const { return file_text(dir_ / "soiamd.log"); }

 private:
  std::filesystem::path dir_, memory_;
  std::vector<std::string> options_;
};

// soiamd's demonstration samples: `n` of a pilot holding one position error with one command.
inline nlohmann::json steady_samples(int n, double ex, double command) {
  nlohmann::json rows = nlohmann::json::array();
  for (int k = 0; k < n; ++k) rows.push_back({ex, 0.5 * ex, -ex, command, -command, 0.5 * command});
  return rows;
}

// A short cartpole job of two workers, checkpointed every other update.
inline nlohmann::json cartpole_job(const std::string& mode, std::int64_t max_steps) {
  return {{"task", "cartpole"},  {"mode", mode},           {"workers", 2},         {"policy", "mlp"},
          {"batch_steps", 2000}, {"max_steps", max_steps}, {"checkpoint_every", 2}};
}

// A quadcrld job's record as its state directory holds it, read and written while no daemon runs.
inline std::filesystem::path job_record_file(const std::filesystem::path& state, const std::string& job) {
  return state / "records" / (job + ".json");
}
inline nlohmann::json job_record(const std::filesystem::path& state, const std::string& job) {
  return nlohmann::json::parse(file_text(job_record_file(state, job)));
}
inline void write_job_record(const std::filesystem::path& state, const nlohmann::json& record) {
  std::ofstream(job_record_file(state, record["id"])) << record.dump();
}

inline std::string submit(Connection& c, const nlohmann::json& spec) {
  const nlohmann::json r = c.request({{"cmd", "submit"}, {"spec", spec}});
  EXPECT_TRUE(r.is_object() && r.value("ok", false)) << r.dump();
  return r.is_object() ? r.value("job", "") : "";
}

inline nlohmann::json job_status(const std::string& socket, const std::string& job) {
  Connection c(socket);
  return c.request({{"cmd", "status"}, {"job", job}})["job"];
}

// Every job's record (an array, by value: a loop over a temporary's member would dangle).
inline nlohmann::json list_jobs(const std::string& socket) {
  Connection c(socket);
  return c.request({{"cmd", "list"}})["jobs"];
}

// Waits until `job` has made `updates` updates; fails (with the job's record) if it ends first.
inline testing::AssertionResult wait_for_updates(const std::string& socket, const std::string& job, int updates) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  for (nlohmann::json status = job_status(socket, job); status.value("updates", 0) < updates; status = job_status(socket, job)) {
    const std::string state = status.value("state", "");
    if (std::chrono::steady_clock::now() > deadline || (state != "queued" && state != "running"))
      return testing::AssertionFailure() << "job " << job << " did not reach " << updates << " updates: " << status.dump();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return testing::AssertionSuccess();
}

// Submits `spec` and waits for its first update: a job that runs.
inline std::string running_job(Connection& c, const std::string& socket, const nlohmann::json& spec) {
  const std::string job = submit(c, spec);
  EXPECT_TRUE(wait_for_updates(socket, job, 1));
  return job;
}

// The state an event or record names; "(no reply)" for a daemon that went away.
inline std::string state_of(const nlohmann::json& event) { return event.is_object() ? event.value("state", "") : "(no reply)"; }

// Watches `job` to its end event; returns it (null if the daemon went away first).
inline nlohmann::json watch_to_end(const std::string& socket, const std::string& job) {
  Connection c(socket);
  nlohmann::json event = c.request({{"cmd", "watch"}, {"job", job}});
  while (!event.is_null() && event.value("event", "") != "end") event = c.reply(120);
  return event;
}

}  // namespace quadcrl::test
