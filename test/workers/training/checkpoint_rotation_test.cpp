// A job killed anywhere in a checkpoint save (kill -9 at checkpoint-rotate:n, inside the n-th
// step of the rotation, or at checkpoint-write, with half of the new file written) leaves
// checkpoint.qcrl whole and loadable and every older version in place, and the restarted
// job's first save puts everything in order again, its temporary files gone.
//
// The save runs in a fresh process: this test program exec'd again with a filter that picks
// the child's test below, because QUADCRL_CRASH_AT is read once per process (and this one
// may have read it already) — so the child sees the variable it is given.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "policy/checkpoint.hpp"
#include "workers/training/checkpointer.hpp"

namespace quadcrl::policy {
namespace {

constexpr int kKeep = 3;  // checkpoint.qcrl, checkpoint.1.qcrl, checkpoint.2.qcrl: two rotation steps

// A small checkpoint numbered by its update count.
Checkpoint checkpoint_at(std::int64_t updates) {
  Checkpoint c;
  c.task = "cartpole";
  c.policy = {};
  c.policy.trunk = Trunk::kMlp;
  c.policy.observation_size = 4;
  c.policy.hidden_size = 8;
  c.policy.trunk_size = 8;
  c.policy.action_size = 1;
  c.value = {Trunk::kMlp, 4, 8, 8, 1};
  c.theta.assign(GaussianPolicy<float>(c.policy).parameter_count(), 0.5f);
  c.phi.assign(Network<float>(c.value).parameter_count(), 0.25f);
  c.normalizer = ObservationNormalizer(4);
  c.counters = {100 * updates, updates, updates, 1.0};
  return c;
}

std::filesystem::path checkpoint_in(const std::filesystem::path& dir) { return dir / "checkpoint.qcrl"; }

std::int64_t updates_in(const std::filesystem::path& path) { return load_checkpoint(path).counters.updates; }

// The child's side: saves checkpoint N into the folder it is given, then exits. Skipped when
// the program runs on its own.
TEST(CheckpointSaveInAChild, SavesTheCheckpointItIsGiven) {
  const char* dir = std::getenv("QUADCRL_TEST_SAVE_DIR");
  const char* updates = std::getenv("QUADCRL_TEST_SAVE_UPDATES");
  if (dir == nullptr || updates == nullptr) GTEST_SKIP() << "run by the CheckpointCrash tests in a child";
  save_checkpoint(checkpoint_in(dir), checkpoint_at(std::atoll(updates)), kKeep);
}

// Saves checkpoint `updates` into `dir` in a fresh process with QUADCRL_CRASH_AT=`crash_at`;
// returns its wait status.
int save_in_child(const std::filesystem::path& dir, std::int64_t updates, const std::string& crash_at) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setenv("QUADCRL_CRASH_AT", crash_at.c_str(), 1);
    ::setenv("QUADCRL_TEST_SAVE_DIR", dir.c_str(), 1);
    ::setenv("QUADCRL_TEST_SAVE_UPDATES", std::to_string(updates).c_str(), 1);
    ::freopen("/dev/null", "w", stdout);  // the child's own test report
    ::execl("/proc/self/exe", "workers_test", "--gtest_filter=CheckpointSaveInAChild.*", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

// The files of `dir` that are none of the kept checkpoints.
std::vector<std::string> leftovers(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const std::string name = entry.path().filename();
    if (name != "checkpoint.qcrl" && name != "checkpoint.1.qcrl" && name != "checkpoint.2.qcrl") names.push_back(name);
  }
  return names;
}

class CheckpointCrash : public ::testing::TestWithParam<const char*> {};

// Saves 1, 2, 3 went through; save 4 is killed at the point; then the restarted job saves 5.
TEST_P(CheckpointCrash, LeavesEveryVersionWholeAndTheNextSaveInOrder) {
  const auto dir = std::filesystem::temp_directory_path() / ("quadcrl-rotation-" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  for (int k = 1; k <= 3; ++k) save_checkpoint(checkpoint_in(dir), checkpoint_at(k), kKeep);

  const int status = save_in_child(dir, 4, GetParam());
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << "the save was not killed at " << GetParam();
  EXPECT_EQ(updates_in(checkpoint_in(dir)), 3) << "checkpoint.qcrl is not the last complete save";
  ASSERT_TRUE(std::filesystem::exists(older_checkpoint(checkpoint_in(dir), 1))) << "checkpoint.1.qcrl is missing";
  const std::int64_t previous = updates_in(older_checkpoint(checkpoint_in(dir), 1));
  EXPECT_TRUE(previous == 2 || previous == 3) << "checkpoint.1.qcrl holds update " << previous;
  ASSERT_TRUE(std::filesystem::exists(older_checkpoint(checkpoint_in(dir), 2))) << "checkpoint.2.qcrl is missing";
  const std::int64_t oldest = updates_in(older_checkpoint(checkpoint_in(dir), 2));
  EXPECT_TRUE(oldest == 1 || oldest == 2) << "checkpoint.2.qcrl holds update " << oldest;

  const workers::Checkpointer restarted(checkpoint_in(dir), 1, kKeep, 3);
  restarted.save(checkpoint_at(5));
  EXPECT_EQ(updates_in(checkpoint_in(dir)), 5);
  EXPECT_EQ(updates_in(older_checkpoint(checkpoint_in(dir), 1)), 3);
  EXPECT_EQ(leftovers(dir), std::vector<std::string>{}) << "temporary files of the killed save were left behind";
  std::filesystem::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(EveryStepOfASave, CheckpointCrash,
                         ::testing::Values("checkpoint-rotate:1", "checkpoint-rotate:2", "checkpoint-write"));

}  // namespace
}  // namespace quadcrl::policy
