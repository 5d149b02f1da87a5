// The respawn budget is a rate: a worker that dies now and then over a long job is always
// respawned, however many times in all; one that dies faster than max_respawns per
// respawn_window ends the job with an error that names the rate. The pool's workers here
// fail at once, and the pool reads a clock the test steps, so each death lands at the time
// the test says.
#include "workers/supervision/worker_pool.hpp"

#include <unistd.h>

#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "workers/jobs/field_error.hpp"
#include "workers/jobs/job_spec.hpp"

namespace quadcrl::workers {
namespace {

constexpr std::int64_t kSecond = 1'000'000'000;

class RespawnRate : public ::testing::Test {
 protected:
  RespawnRate()
      : store_(shm::ParameterStore::create("test-respawn-" + std::to_string(::getpid()), {1, 0, 1, 16, 0, 0})),
        log_([this](const std::string& line) { lines_.push_back(line); }) {}

  // One worker that exits with code 1 as soon as it starts; 3 respawns within 60 s.
  WorkerPool failing_pool() {
    WorkerPoolConfig config{.workers = 1, .max_respawns = 3, .respawn_window_s = 60.0, .max_steps = 1};
    config.respawn_clock = [this] { return now_ns_; };
    return WorkerPool(
        config, store_, [](int) { return 1; }, log_);
  }

  // Reaps until the worker's next death has been dealt with: respawned (a new log line) or
  // the job given up (reap throws). Gives up itself, failing, if the worker never dies.
  void reap_next_death(WorkerPool& pool) {
    const std::size_t before = lines_.size();
    for (int round = 0; round < 10'000 && lines_.size() == before; ++round) {
      pool.reap(false);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ASSERT_GT(lines_.size(), before) << "the worker did not die";
  }

  shm::ParameterStore store_;
  std::vector<std::string> lines_;
  const LogLine log_;
  std::int64_t now_ns_ = 0;
};

TEST_F(RespawnRate, DeathsSpacedOutOverALongJobAreAlwaysRespawned) {
  WorkerPool pool = failing_pool();
  pool.spawn_all();
  for (int death = 1; death <= 10; ++death) {
    now_ns_ += 30 * kSecond;  // two deaths per minute: under 3 per 60 s
    ASSERT_NO_THROW(reap_next_death(pool)) << "death " << death;
    ASSERT_FALSE(HasFatalFailure());
    EXPECT_NE(lines_.back().find("respawning"), std::string::npos) << lines_.back();
  }
  EXPECT_EQ(pool.running(), 1);
  EXPECT_FALSE(store_.stop_requested());
}

TEST_F(RespawnRate, DeathsFasterThanTheRateEndTheJobNamingIt) {
  WorkerPool pool = failing_pool();
  pool.spawn_all();
  for (int death = 1; death <= 3; ++death) {
    now_ns_ += kSecond;
    reap_next_death(pool);
    ASSERT_FALSE(HasFatalFailure());
    EXPECT_NE(lines_.back().find("respawning (" + std::to_string(death) + " of 3 in the last 60 s)"), std::string::npos)
        << lines_.back();
  }
  now_ns_ += kSecond;  // the 4th death within 4 s
  try {
    reap_next_death(pool);
    FAIL() << "a 4th death within 60 s was respawned: " << lines_.back();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("giving up: 3 respawns in the last 60 s already (max_respawns per respawn_window)"),
              std::string::npos)
        << e.what();
  }
  EXPECT_TRUE(store_.stop_requested());
  EXPECT_EQ(pool.running(), 0);
}

TEST_F(RespawnRate, OldDeathsLeaveTheWindow) {
  WorkerPool pool = failing_pool();
  pool.spawn_all();
  for (int death = 1; death <= 3; ++death) reap_next_death(pool);  // all at time 0
  now_ns_ = 60 * kSecond;                                          // the three are a window ago
  ASSERT_NO_THROW(reap_next_death(pool));
  EXPECT_NE(lines_.back().find("respawning (1 of 3 in the last 60 s)"), std::string::npos) << lines_.back();
}

TEST(RespawnRateSpec, IsReadAndCheckedLikeEveryField) {
  const JobSpec spec = job_spec_from_json({{"max_respawns", 10}, {"respawn_window", 3600.0}});
  EXPECT_EQ(spec.max_respawns, 10);
  EXPECT_EQ(spec.respawn_window, 3600.0);
  EXPECT_EQ(JobSpec{}.max_respawns, 3);
  EXPECT_EQ(JobSpec{}.respawn_window, 60.0);
  EXPECT_THROW(job_spec_from_json({{"max_respawns", -1}}), FieldError);
  try {
    job_spec_from_json({{"respawn_window", 0.0}});
    FAIL() << "a window of 0 s was accepted";
  } catch (const FieldError& e) {
    EXPECT_EQ(e.field, "respawn_window");
  }
}

}  // namespace
}  // namespace quadcrl::workers
