// The MuJoCo tasks: dimensions and bounds, reward and termination on hand-made states,
// determinism for a seed, divergence counted, and clear errors for missing or mismatched
// model files.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim/env_factory.hpp"
#include "sim/mujoco/mujoco_env.hpp"
#include "test/allocation_counter.hpp"

namespace quadcrl::sim {
namespace {

MujocoConfig task(MujocoTask t, std::filesystem::path model = {}, std::int64_t episode_steps = 0) {
  MujocoConfig c;
  c.task = t;
  c.model = std::move(model);
  c.max_episode_steps = episode_steps;
  return c;
}

std::vector<double> roll_out(MujocoEnv& env, std::uint64_t seed, int steps) {
  std::vector<double> obs(env.spec().observation_size), trace;
  env.reset(seed, obs);
  std::vector<double> action(env.spec().action_size);
  for (int k = 0; k < steps; ++k) {
    for (std::size_t i = 0; i < action.size(); ++i) action[i] = 0.5 * std::sin(0.3 * k + static_cast<double>(i));
    const StepResult r = env.step(action, obs);
    trace.insert(trace.end(), obs.begin(), obs.end());
    trace.push_back(r.reward);
  }
  return trace;
}

TEST(MujocoPendulum, DimensionsBoundsRewardAndTermination) {
  MujocoEnv env(task(MujocoTask::kInvertedPendulum));
  const EnvSpec& s = env.spec();
  EXPECT_EQ(s.name, "mujoco:inverted-pendulum");
  EXPECT_EQ(s.observation_size, 4);
  ASSERT_EQ(s.action_size, 1);
  EXPECT_EQ(s.action_low[0], -3.0);
  EXPECT_EQ(s.action_high[0], 3.0);
  EXPECT_NEAR(s.control_period_s, 0.04, 1e-12);
  EXPECT_EQ(s.max_episode_steps, 1000);
  std::vector<double> obs(4);
  env.reset(1, obs);
  for (double v : obs) EXPECT_LE(std::abs(v), 0.01);  // reset noise ±0.01
  const double none[1] = {0.0};
  StepResult r = env.step(none, obs);
  EXPECT_EQ(r.reward, 1.0);
  EXPECT_FALSE(r.terminated);
  // A hand-made state: the pole at 0.25 rad is past the 0.2-rad limit.
  env.data()->qpos[1] = 0.25;
  mj_forward(env.model(), env.data());
  EXPECT_TRUE(env.is_terminal());
  env.observe(obs);
  EXPECT_DOUBLE_EQ(obs[1], 0.25);
  // Left alone, the pole falls and ends the episode.
  env.reset(2, obs);
  int steps = 0;
  for (r = {}; !r.terminated && steps < 1000; ++steps) r = env.step(none, obs);
  EXPECT_TRUE(r.terminated);
  EXPECT_LT(steps, 200);
  const double nan[1] = {std::nan("")};
  EXPECT_THROW(env.step(nan, obs), std::invalid_argument);
}

TEST(MujocoReacher, ObservationRewardAndNoTermination) {
  MujocoEnv env(task(MujocoTask::kReacher));
  const EnvSpec& s = env.spec();
  EXPECT_EQ(s.observation_size, 11);
  ASSERT_EQ(s.action_size, 2);
  EXPECT_EQ(s.action_low[1], -1.0);
  EXPECT_NEAR(s.control_period_s, 0.02, 1e-12);
  EXPECT_EQ(s.max_episode_steps, 50);
  std::vector<double> obs(11);
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    env.reset(seed, obs);
    EXPECT_LE(std::hypot(obs[4], obs[5]), 0.2 + 1e-12);  // target in the 0.2-m disc
  }
  // Hand-made: arm straight along x (fingertip at 0.21 m), target at (0.21, 0.1).
  mjData* d = env.data();
  d->qpos[0] = d->qpos[1] = 0;
  d->qpos[2] = 0.21;
  d->qpos[3] = 0.1;
  mj_forward(env.model(), d);
  env.observe(obs);
  EXPECT_NEAR(obs[0], 1.0, 1e-12);  // cos of both joints
  EXPECT_NEAR(obs[2], 0.0, 1e-12);
  EXPECT_NEAR(obs[8], 0.0, 1e-9);  // fingertip − target
  EXPECT_NEAR(obs[9], -0.1, 1e-9);
  const double push[2] = {0.5, -0.5};
  const StepResult r = env.step(push, obs);
  EXPECT_NEAR(r.reward, -std::hypot(obs[8], obs[9], obs[10]) - 0.5, 1e-9);
  EXPECT_FALSE(r.terminated);
  MujocoEnv limited(task(MujocoTask::kReacher, {}, 7));
  limited.reset(1, obs);
  StepResult last;
  for (int k = 0; k < 7; ++k) last = limited.step(push, obs);
  EXPECT_TRUE(last.truncated);
}

TEST(MujocoTasks, SameSeedIsBitIdenticalOtherSeedDiffers) {
  for (MujocoTask t : {MujocoTask::kInvertedPendulum, MujocoTask::kReacher}) {
    MujocoEnv a(task(t)), b(task(t));
    EXPECT_EQ(roll_out(a, 3, 40), roll_out(b, 3, 40));
    EXPECT_NE(roll_out(a, 3, 40), roll_out(b, 4, 40));
  }
}

// Steady state: after a first step, stepping (contacts included) and starting the next
// episode allocate nothing, inside libmujoco either.
TEST(MujocoTasks, StepAllocatesNothing) {
  for (MujocoTask t : {MujocoTask::kInvertedPendulum, MujocoTask::kReacher, MujocoTask::kHumanoid}) {
    MujocoEnv env(task(t));
    std::vector<double> obs(env.spec().observation_size), action(env.spec().action_size, 0.1);
    env.reset(1, obs);
    env.step(action, obs);
    EXPECT_EQ(quadcrl::testing::allocations_during([&] {
                for (int k = 0; k < 200; ++k) {
                  action[k % action.size()] = 0.4 * std::sin(0.3 * k);
                  const StepResult r = env.step(action, obs);
                  if (r.terminated || r.truncated) env.reset(k, obs);
                }
              }),
              0)
        << env.spec().name;
  }
}

// scripts/setup-deps installs libmujoco-samples, so the model must be there.
TEST(MujocoHumanoid, DebiansModelWithItsObservationAndTermination) {
  ASSERT_NO_THROW(default_mujoco_model(MujocoTask::kHumanoid));
  MujocoEnv env(task(MujocoTask::kHumanoid));
  EXPECT_EQ(env.model()->nv, 27);
  EXPECT_EQ(env.model()->nu, 21);
  const EnvSpec& s = env.spec();
  EXPECT_EQ(s.observation_size, 26 + 27 + (10 + 6 + 6) * env.model()->nbody + 27);
  std::vector<double> obs(s.observation_size), action(21, 0.0);
  env.reset(1, obs);
  EXPECT_NEAR(obs[0], 1.5 - 0.0, 0.02);  // qpos[2]: the torso starts 1.5 m up
  const StepResult r = env.step(action, obs);
  EXPECT_NEAR(r.reward, 5.0, 0.5);  // alive, barely moving, no effort
  env.data()->qpos[2] = 0.9;        // fallen
  EXPECT_TRUE(env.is_terminal());
}

TEST(MujocoTasks, MissingOrMismatchedModelsAreRefusedByName) {
  const auto missing = std::filesystem::temp_directory_path() / "no_such_model.xml";
  try {
    MujocoEnv env(task(MujocoTask::kReacher, missing));
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_model.xml"), std::string::npos) << e.what();
  }
  const auto broken = std::filesystem::temp_directory_path() / "broken_model.xml";
  std::ofstream(broken) << "<mujoco><worldbody><body></mujoco>";
  EXPECT_THROW(MujocoEnv(task(MujocoTask::kReacher, broken)), std::runtime_error);
  try {  // the pendulum's model has no fingertip and the wrong joints for the reacher
    MujocoEnv env(task(MujocoTask::kReacher, default_mujoco_model(MujocoTask::kInvertedPendulum)));
    ADD_FAILURE();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("does not fit mujoco:reacher"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_mujoco_task("mujoco:ant"), std::invalid_argument);
  EXPECT_FALSE(is_task("mujoco:ant"));
  EXPECT_TRUE(is_task("mujoco:reacher"));
  EnvOptions o;
  o.episode_steps = 30;
  EXPECT_EQ(make_env("mujoco:inverted-pendulum", o)->spec().max_episode_steps, 30);
}

// The allocation counter's point: it counts the allocations inside libmujoco too.
TEST(AllocationCounter, CountsAllocationsInsideLibmujoco) {
  MujocoConfig config;
  config.task = MujocoTask::kReacher;
  const MujocoEnv env(config);
  mjData* data = nullptr;
  EXPECT_GT(quadcrl::testing::allocations_during([&] { data = mj_makeData(env.model()); }), 0);
  mj_deleteData(data);
}

}  // namespace
}  // namespace quadcrl::sim
