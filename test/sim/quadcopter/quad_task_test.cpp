// The tasks behind the Env interface: determinism, observations, rewards, terminal states,
// bad input, and no allocation while stepping; the AR.Drone command interface on the hover
// task, a target that moves, and the state estimate the controller sees (sensing).
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "sim/quadcopter/quad_task.hpp"
#include "test/allocation_counter.hpp"
#include "test/sim/quadcopter/flight_rig.hpp"

namespace quadcrl::sim {
namespace {

using testing::drone_hover;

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
  EXPECT_EQ(first, roll_out(b, 7, 60));  // another instance
  EXPECT_EQ(first, roll_out(a, 7, 60));  // the same instance after more episodes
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

INSTANTIATE_TEST_SUITE_P(
    Tasks, TaskKinds, ::testing::Values(TaskKind::kHover, TaskKind::kPole, TaskKind::kPoleFree), [](const auto& info) {
      return std::string(info.param == TaskKind::kHover ? "Hover" : info.param == TaskKind::kPole ? "Pole" : "PoleFree");
    });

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
  c.kind = TaskKind::kPoleFree;
  c.pole.radius_m = 0.6;  // rounded ends longer than the pole
  EXPECT_TRUE(refused(c, "radius_m"));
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

TEST(DroneInterface, HoverTaskTakesTheFourAxisCommandAndReportsAltitude) {
  QuadTask task(drone_hover());
  EXPECT_EQ(task.spec().action_size, 4);
  EXPECT_EQ(task.spec().observation_size, 11);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(task.spec().action_low[k], -1.0);
    EXPECT_EQ(task.spec().action_high[k], 1.0);
  }
  std::vector<double> obs(11);
  task.reset(1, obs);
  // Full climb for 2 s: 0.7 m/s at most, so between 0.8 and 1.4 m up, and the climb rate shows.
  const std::array<double, 4> climb{0, 0, 0, 1};
  for (int k = 0; k < 40; ++k) task.step(climb, obs);
  EXPECT_GT(obs[kDroneAltitude], 0.8);
  EXPECT_LT(obs[kDroneAltitude], 1.4);
  EXPECT_NEAR(obs[kDroneClimbRate], 0.7, 0.07);  // the vertical-speed loop is proportional: within 10%
  EXPECT_NEAR(obs[kDroneHeading], 0.0, 0.01);
  // Pitch forward (< 0) flies towards +x, roll right (> 0) towards +y.
  task.reset(1, obs);
  const std::array<double, 4> forward_right{0.5, -0.5, 0, 0};
  for (int k = 0; k < 20; ++k) task.step(forward_right, obs);
  EXPECT_GT(obs[0], 0.2);
  EXPECT_GT(obs[1], 0.2);
  const std::array<double, 4> nan{0, std::nan(""), 0, 0};
  EXPECT_THROW(task.step(nan, obs), std::invalid_argument);
}

TEST(MovingTarget, ObservationFollowsTheTargetAndResetRestoresIt) {
  QuadTask task(drone_hover());
  std::vector<double> obs(11);
  task.reset(1, obs);
  const double x0 = obs[0];
  task.set_target(1.0, -2.0, task.config().controller.target_altitude_m + 0.5);
  task.observe(obs);
  EXPECT_NEAR(obs[0], x0 - 1.0, 1e-12);
  EXPECT_NEAR(obs[kDroneAltitude], -0.5, 0.05);
  EXPECT_THROW(task.set_target(0, 0, -1), std::invalid_argument);
  EXPECT_THROW(task.set_target(std::nan(""), 0, 1), std::invalid_argument);
  task.reset(1, obs);
  EXPECT_DOUBLE_EQ(obs[0], x0);
}

TEST(Sensing, OffMeansTheTrueStateAndLatencyDelaysItByWholeSteps) {
  TaskConfig late = drone_hover();
  late.sensing.latency_s = 0.1;  // two control periods at 20 Hz
  QuadTask truth(drone_hover()), delayed(late);
  std::vector<double> a(11), b(11);
  truth.reset(3, a);
  delayed.reset(3, b);
  EXPECT_EQ(a, b);
  std::vector<std::vector<double>> seen{a};
  const std::array<double, 4> command{0.3, -0.2, 0, 0.5};
  for (int k = 1; k <= 10; ++k) {
    truth.step(command, a);
    delayed.step(command, b);
    seen.push_back(a);
    const std::vector<double>& expected = seen[k >= 2 ? k - 2 : 0];
    for (int i = 0; i < 11; ++i) EXPECT_NEAR(b[i], expected[i], 1e-12) << "step " << k << " value " << i;
  }
}

TEST(Sensing, PositionErrorHasTheConfiguredSpreadAndMovesSmoothly) {
  TaskConfig c = drone_hover();
  c.episode_s = 1000;
  c.sensing.position_sigma_m = 0.04;
  c.sensing.position_smoothing_s = 0.5;
  QuadTask truth(drone_hover()), sensed(c);
  std::vector<double> a(11), b(11);
  double sum2 = 0, step2 = 0, previous = 0;
  const int steps = 20000;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    truth.reset(seed, a);
    sensed.reset(seed, b);
    previous = b[0] - a[0];
    for (int k = 0; k < steps / 4; ++k) {
      const std::array<double, 4> hold{0, 0, 0, 0};
      truth.step(hold, a);
      sensed.step(hold, b);
      const double error = b[0] - a[0];
      sum2 += error * error;
      step2 += (error - previous) * (error - previous);
      previous = error;
    }
  }
  // Per control period Δ = 0.05 s the OU error w moves as w' = a·w + σ·√(1 − a²)·n with
  // a = e^(−Δ/τ), τ = 1 s, and the estimate follows it as p' = p + s·(w' − p) with
  // s = 1 − b, b = e^(−Δ/T), T = 0.5 s. Summing the geometric series of that filter over the
  // OU's autocovariance σ²·a^|i−j| gives the stationary spread and step size:
  //   Var p = σ²·(1 − b)(1 + ab) / ((1 + b)(1 − ab)),
  //   E (p' − p)² = s²·σ²·(1 + Var p / σ² − 2·s·a / (1 − ab)).
  const double a_ou = std::exp(-0.05 / 1.0), b_lp = std::exp(-0.05 / 0.5), s_gain = 1 - b_lp, sigma_ou = 0.04;
  const double expected_var = sigma_ou * sigma_ou * (1 - b_lp) * (1 + a_ou * b_lp) / ((1 + b_lp) * (1 - a_ou * b_lp));
  const double expected_step2 =
      s_gain * s_gain * (sigma_ou * sigma_ou + expected_var - 2 * sigma_ou * sigma_ou * s_gain * a_ou / (1 - a_ou * b_lp));
  // 20,000 samples with a correlation time of ≈ 30 steps: ≈ 800 independent ones, so the
  // estimates scatter by ≈ 2.5 % (1 s.e.); 8 % is three of them.
  EXPECT_NEAR(std::sqrt(sum2 / steps) / std::sqrt(expected_var), 1.0, 0.08);     // ≈ 0.0327 m
  EXPECT_NEAR(std::sqrt(step2 / steps) / std::sqrt(expected_step2), 1.0, 0.08);  // ≈ 2.3 mm
  RecordProperty("sigma_m", std::to_string(std::sqrt(sum2 / steps)));
  RecordProperty("step_rms_m", std::to_string(std::sqrt(step2 / steps)));
}

TEST(Sensing, ATargetChangeAppliesAtOnceThroughTheLatencyAndVelocitiesAreNoisy) {
  TaskConfig c = drone_hover();
  c.sensing.latency_s = 0.15;
  c.sensing.velocity_sigma_mps = 0.05;
  QuadTask task(c);
  std::vector<double> obs(11), before(11);
  task.reset(2, obs);
  const std::array<double, 4> command{0.2, 0.1, 0, 0.3};
  for (int k = 0; k < 5; ++k) task.step(command, obs);
  before = obs;
  const QuadTask::Target t = task.target();
  task.set_target(t.x_m + 1.0, t.y_m - 0.5, t.altitude_m + 0.25);
  task.observe(obs);  // the same (old) estimate, seen against the new target
  EXPECT_NEAR(obs[0], before[0] - 1.0, 1e-12);
  EXPECT_NEAR(obs[1], before[1] + 0.5, 1e-12);
  EXPECT_NEAR(obs[kDroneAltitude], before[kDroneAltitude] - 0.25, 1e-12);
  EXPECT_EQ(obs[4], before[4]);  // velocities are not re-drawn by observe()
  // White velocity noise: the estimate's velocity differs from the truth by ~0.05 m/s.
  QuadTask truth(drone_hover());
  TaskConfig noisy = drone_hover();
  noisy.sensing.velocity_sigma_mps = 0.05;
  QuadTask sensed(noisy);
  std::vector<double> a(11), b(11);
  truth.reset(3, a);
  sensed.reset(3, b);
  double sum2 = 0;
  for (int k = 0; k < 400; ++k) {
    truth.step(command, a);
    sensed.step(command, b);
    sum2 += (b[4] - a[4]) * (b[4] - a[4]);
    EXPECT_DOUBLE_EQ(b[0], a[0]);  // positions untouched
  }
  EXPECT_NEAR(std::sqrt(sum2 / 400), 0.05, 0.01);
}

TEST(Sensing, BadConfigurationIsRefusedByName) {
  TaskConfig c = drone_hover();
  c.sensing.latency_s = 3;
  EXPECT_THROW({ QuadTask t(c); }, std::invalid_argument);
  c = drone_hover();
  c.sensing.position_sigma_m = -1;
  EXPECT_THROW({ QuadTask t(c); }, std::invalid_argument);
}

TEST(Sensing, StepAllocatesNothing) {
  TaskConfig c = drone_hover();
  c.sensing = {0.04, 1.0, 0.5, 0.05, 0.1};
  QuadTask task(c);
  std::vector<double> obs(11);
  task.reset(1, obs);
  const std::array<double, 4> hold{0, 0, 0, 0};
  task.step(hold, obs);  // warm-up: ODE sizes its arena on the first step
  EXPECT_EQ(quadcrl::testing::allocations_during([&] {
              for (int k = 0; k < 100; ++k) task.step(hold, obs);
            }),
            0);
}

}  // namespace
}  // namespace quadcrl::sim
