// The tasks behind the Env interface: determinism, observations, rewards, terminal states,
// bad input, and no allocation while stepping.
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "sim/quadcopter/quad_task.hpp"
#include "test/allocation_counter.hpp"

namespace quadcrl::sim {
namespace {

TaskConfig config_for(TaskKind kind) {
  TaskConfig c;
  c.kind = kind;
  return c;
}

TaskConfig disturbed(TaskKind kind) {
  TaskConfig c = config_for(kind);
  c.disturbance.wind_force_n = {0.3, -0.1, 0.0};
  c.disturbance.gust_sigma_n = 0.1;
  c.disturbance.actuator_noise = 0.01;
  return c;
}

// Resets, then holds `action` for `steps` steps or until a terminal state.
StepResult hold_action(QuadTask& task, std::uint64_t seed, std::array<double, 2> action, int steps) {
  std::vector<double> obs(task.spec().observation_size);
  task.reset(seed, obs);
  StepResult r;
  for (int k = 0; k < steps && !r.terminated; ++k) r = task.step(action, obs);
  return r;
}

// Observations of `steps` steps of a fixed action sequence.
std::vector<double> roll_out(QuadTask& task, std::uint64_t seed, int steps) {
  const int n = task.spec().observation_size;
  std::vector<double> obs(n), trace;
  task.reset(seed, obs);
  trace.insert(trace.end(), obs.begin(), obs.end());
  for (int k = 0; k < steps; ++k) {
    const double action[2] = {0.5 * std::sin(0.1 * k), 0.3 * std::cos(0.07 * k)};
    const StepResult r = task.step(action, obs);
    trace.insert(trace.end(), obs.begin(), obs.end());
    trace.push_back(r.reward);
  }
  return trace;
}

class TaskKinds : public ::testing::TestWithParam<TaskKind> {};

TEST_P(TaskKinds, SameSeedIsBitIdenticalOtherSeedDiffers) {
  QuadTask a(disturbed(GetParam())), b(disturbed(GetParam()));
  const auto first = roll_out(a, 7, 60);
  EXPECT_EQ(first, roll_out(b, 7, 60));   // another instance
  EXPECT_EQ(first, roll_out(a, 7, 60));   // the same instance after more episodes
  EXPECT_NE(first, roll_out(a, 8, 60));
}

TEST_P(TaskKinds, DimensionsAndBoundsFollowTheThesis) {
  QuadTask task(config_for(GetParam()));
  const EnvSpec& spec = task.spec();
  EXPECT_EQ(spec.observation_size, GetParam() == TaskKind::kHover ? 8 : 12);
  EXPECT_EQ(spec.action_size, 2);
  EXPECT_NEAR(spec.action_high[0], 9.81 * std::tan(15.0 * std::numbers::pi / 180.0), 1e-9);
  EXPECT_EQ(spec.max_episode_steps, 800);  // 40 s at 20 Hz
  EXPECT_DOUBLE_EQ(spec.control_period_s, 0.05);
}

// Allocations of `steps` steps after a first one (the physics sizes its buffers then), with
// varying actions and each episode restarted as it ends.
long steady_state_allocations(QuadTask& task, int steps) {
  std::vector<double> obs(task.spec().observation_size), action(task.spec().action_size, 0.1);
  task.reset(3, obs);
  task.step(action, obs);
  return quadcrl::testing::allocations_during([&] {
    for (int k = 0; k < steps; ++k) {
      action[k % action.size()] = 0.4 * std::sin(0.2 * k);
      const StepResult r = task.step(action, obs);
      if (r.terminated || r.truncated) task.reset(k, obs);
    }
  });
}

TEST_P(TaskKinds, StepAllocatesNothing) {
  TaskConfig c = disturbed(GetParam());
  c.episode_s = 5.0;  // 100 steps: restarts too
  QuadTask task(c);
  EXPECT_EQ(steady_state_allocations(task, 300), 0);
}

TEST(CvodeHover, StepAllocatesNothing) {
  TaskConfig c = disturbed(TaskKind::kHover);
  c.physics = PhysicsBackend::kCvode;
  c.episode_s = 5.0;
  QuadTask task(c);
  EXPECT_EQ(steady_state_allocations(task, 300), 0);
}

TEST_P(TaskKinds, NonFiniteActionIsRefusedWithItsIndex) {
  QuadTask task(config_for(GetParam()));
  std::vector<double> obs(task.spec().observation_size);
  task.reset(1, obs);
  const double nan_action[2] = {0.0, std::numeric_limits<double>::quiet_NaN()};
  try {
    task.step(nan_action, obs);
    FAIL() << "a NaN action was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("action[1] is NaN"), std::string::npos) << e.what();
  }
  const double inf_action[2] = {std::numeric_limits<double>::infinity(), 0.0};
  EXPECT_THROW(task.step(inf_action, obs), std::invalid_argument);
  const double short_action[1] = {0.0};
  EXPECT_THROW(task.step(short_action, obs), std::invalid_argument);
}

INSTANTIATE_TEST_SUITE_P(Tasks, TaskKinds, ::testing::Values(TaskKind::kHover, TaskKind::kPole, TaskKind::kPoleFree),
                         [](const auto& info) { return std::string(info.param == TaskKind::kHover  ? "Hover"
                                                                   : info.param == TaskKind::kPole ? "Pole"
                                                                                                   : "PoleFree"); });

TEST(HoverTask, OutOfRangeActionsAreClipped) {
  TaskConfig c;
  c.initial_noise = {0, 0, 0, 0, 0};
  QuadTask clipped(c), at_bound(c);
  std::vector<double> a(8), b(8);
  clipped.reset(1, a);
  at_bound.reset(1, b);
  const double big[2] = {100.0, -100.0};
  const double bound[2] = {clipped.spec().action_high[0], clipped.spec().action_low[1]};
  for (int k = 0; k < 10; ++k) {
    clipped.step(big, a);
    at_bound.step(bound, b);
  }
  EXPECT_EQ(a, b);
}

TEST(HoverTask, RewardAndObservationAtAKnownOffset) {
  TaskConfig c;
  c.initial_noise = {0, 0, 0, 0, 0};
  c.start_x_m = 0.3;
  c.start_y_m = -0.4;
  QuadTask task(c);
  std::vector<double> obs(8);
  task.reset(1, obs);
  EXPECT_DOUBLE_EQ(obs[0], 0.3);
  EXPECT_DOUBLE_EQ(obs[1], -0.4);
  const double zero[2] = {0.0, 0.0};
  const StepResult r = task.step(zero, obs);
  const double expected = -(obs[0] * obs[0] + obs[1] * obs[1] + 0.01 * (obs[4] * obs[4] + obs[5] * obs[5]));
  EXPECT_NEAR(r.reward, expected, 1e-12);
  EXPECT_NEAR(r.reward, -0.25, 0.01);
  EXPECT_FALSE(r.terminated);
}

TEST(HoverTask, LeavingTheSquareIsTerminalWithThePenalty) {
  TaskConfig c;
  c.start_x_m = 2.45;
  QuadTask task(c);
  const StepResult r = hold_action(task, 1, {2.0, 0.0}, 40);
  ASSERT_TRUE(r.terminated);
  EXPECT_TRUE(r.info.left_area);
  EXPECT_FALSE(r.truncated);
  EXPECT_EQ(r.reward, -1000.0);
}

TEST(HoverTask, TimeLimitTruncatesWithoutTerminating) {
  TaskConfig c;
  c.episode_s = 1.0;
  QuadTask task(c);
  const StepResult r = hold_action(task, 1, {0.0, 0.0}, 20);
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_EQ(r.info.elapsed_steps, 20);
  EXPECT_DOUBLE_EQ(r.info.time_s, 1.0);
}

TEST(PoleTask, UncontrolledPoleFallsAndEndsTheEpisode) {
  for (TaskKind kind : {TaskKind::kPole, TaskKind::kPoleFree}) {
    QuadTask task(config_for(kind));
    std::vector<double> obs(12);
    task.reset(5, obs);
    const double zero[2] = {0.0, 0.0};
    StepResult r = task.step(zero, obs);
    EXPECT_NEAR(r.reward, 20.0, 0.01);  // upright at first: the survival bonus
    for (int k = 0; k < 200 && !r.terminated; ++k) r = task.step(zero, obs);
    ASSERT_TRUE(r.terminated) << task_name(kind);
    EXPECT_TRUE(r.info.pole_fell) << task_name(kind);
    EXPECT_EQ(r.reward, -2000.0);
  }
}

TEST(TaskConfig, NonPhysicalConfigurationsAreRefusedByName) {
  auto refused = [](TaskConfig c, const std::string& field) {
    try {
      QuadTask task(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what()).find(field) != std::string::npos ? ::testing::AssertionSuccess()
                                                                    : ::testing::AssertionFailure() << e.what();
    }
    return ::testing::AssertionFailure() << "accepted a bad " << field;
  };
  TaskConfig c;
  c.physics_rate_hz = 0.0;
  EXPECT_TRUE(refused(c, "physics_rate_hz"));
  c = {};
  c.physics_rate_hz = 510.0;
  EXPECT_TRUE(refused(c, "whole multiple"));
  c = {};
  c.quad.mass_kg = -0.42;
  EXPECT_TRUE(refused(c, "mass_kg"));
  c = {};
  c.quad.inertia_kgm2 = {1e-3, 1e-3, 5e-3};
  EXPECT_TRUE(refused(c, "triangle inequality"));
  c = {};
  c.quad.thrust_to_weight = 0.9;
  EXPECT_TRUE(refused(c, "thrust_to_weight"));
  c = {};
  c.kind = TaskKind::kPole;
  c.physics = PhysicsBackend::kCvode;
  EXPECT_TRUE(refused(c, "no pole"));
  c = {};
  c.kind = TaskKind::kPole;
  c.pole.com_from_base_m = 2.0;
  EXPECT_TRUE(refused(c, "com_from_base_m"));
  c = {};
  c.disturbance.gust_sigma_n = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(refused(c, "gust sigma"));
  c = {};
  c.controller.target_altitude_m = 0.0;
  EXPECT_TRUE(refused(c, "target_altitude_m"));
}

TEST(TaskNames, ParseAndRefuse) {
  EXPECT_EQ(parse_task_kind("pole-free"), TaskKind::kPoleFree);
  EXPECT_EQ(parse_physics_backend("cvode"), PhysicsBackend::kCvode);
  EXPECT_THROW(parse_task_kind("hoover"), std::invalid_argument);
  EXPECT_THROW(parse_physics_backend("bullet"), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::sim
