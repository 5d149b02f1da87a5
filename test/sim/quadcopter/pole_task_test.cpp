// The pole tasks as a controller sees them: what the 12-D observation says of the pole's
// motion, how the free pole stands on its platform, and that a scripted balancer that keeps
// the pole on its joint up for 40 s keeps the free pole up as well.
#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <vector>

#include <gtest/gtest.h>

#include "sim/quadcopter/quad_task.hpp"

namespace quadcrl::sim {
namespace {

constexpr int kObsX = 0, kObsVx = 4, kPoleX = 8, kPoleVx = 10;

TaskConfig pole_config(TaskKind kind) {
  TaskConfig c;
  c.kind = kind;
  return c;
}

// A cascade balancer on the 12-D observation: the quadcopter accelerates under the pole's
// centre of mass (P, Ṗ) and, to come home, leans the pole towards the target — so the
// position and velocity gains enter with the sign a cart-pole's LQR gives them.
std::array<double, 2> balance(std::span<const double> o) {
  constexpr double kPole = 50.0, kPoleRate = 10.0, kPosition = 0.3, kVelocity = 0.6;
  std::array<double, 2> a{};
  for (int i = 0; i < 2; ++i)
    a[i] = kPole * o[kPoleX + i] + kPoleRate * o[kPoleVx + i] + kPosition * o[kObsX + i] + kVelocity * o[kObsVx + i];
  return a;
}

struct BalancedFlight {
  int steps = 0;              // control steps survived
  double foot_drift_m = 0.0;  // farthest the pole's foot got from where it stood, platform frame
};

BalancedFlight fly_balanced(TaskKind kind, std::uint64_t seed) {
  QuadTask task(pole_config(kind));
  std::vector<double> obs(task.spec().observation_size);
  task.reset(seed, obs);
  auto foot = [&] {
    const QuadState& s = task.quad_state();
    return Eigen::Vector3d(s.attitude.conjugate() * (task.pole_state()->base_m - s.position_m));
  };
  const Eigen::Vector3d start = foot();
  BalancedFlight flight;
  for (StepResult r; flight.steps < task.spec().max_episode_steps && !r.terminated;) {
    r = task.step(balance(obs), obs);
    flight.foot_drift_m = std::max(flight.foot_drift_m, (foot() - start).head<2>().norm());
    if (!r.terminated) ++flight.steps;
  }
  return flight;
}

TEST(PoleTasks, ABalancerThatHoldsThePoleOnItsJointHoldsTheFreePoleToo) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    EXPECT_EQ(fly_balanced(TaskKind::kPole, seed).steps, 800) << "seed " << seed;
    EXPECT_EQ(fly_balanced(TaskKind::kPoleFree, seed).steps, 800) << "seed " << seed;
  }
}

// The foot rolls on the platform by its radius times the pole's tilt changes (millimetres);
// it must not walk across it: the observation shows the centre of mass relative to the body,
// which tells a controller the pole's tilt only while the foot stays where it stood.
TEST(PoleFree, FootStaysWhereItStoodWhileBalanced) {
  for (std::uint64_t seed = 1; seed <= 3; ++seed)
    EXPECT_LT(fly_balanced(TaskKind::kPoleFree, seed).foot_drift_m, 0.002) << "seed " << seed;
}

// An inverted pendulum: upright and undisturbed it stays up until rounding errors have grown
// (e-folding time √(I_base / m g d) ≈ 0.29 s), on its joint and on its foot alike.
TEST(PoleTasks, UprightUndisturbedPoleStaysUpSecondsWithoutControlThenFalls) {
  for (TaskKind kind : {TaskKind::kPole, TaskKind::kPoleFree}) {
    TaskConfig c = pole_config(kind);
    c.initial_noise = {0.0, 0.0, 0.0, 0.0, 0.0};
    QuadTask task(c);
    std::vector<double> obs(12);
    task.reset(1, obs);
    const double hold[2] = {0.0, 0.0};
    int steps = 0;
    StepResult r;
    for (; steps < 800 && !r.terminated; ++steps) r = task.step(hold, obs);
    EXPECT_GE(steps * task.spec().control_period_s, 5.0) << task_name(kind);
    EXPECT_TRUE(r.info.pole_fell) << task_name(kind);
  }
}

// P and Ṗ: the pole's centre of mass relative to the body and its velocity relative to the
// body's, in the world's (= the held heading's) axes — Ṗ is the derivative of P.
TEST(PoleTasks, ObservedPoleVelocityIsTheDerivativeOfItsObservedPosition) {
  for (TaskKind kind : {TaskKind::kPole, TaskKind::kPoleFree}) {
    QuadTask task(pole_config(kind));
    std::vector<double> obs(12), previous;
    task.reset(3, obs);
    const double dt = task.spec().control_period_s;
    double largest_speed = 0.0;
    for (int k = 0; k < 40; ++k) {
      previous = obs;
      std::array<double, 2> action = balance(obs);
      action[0] += 0.8 * std::sin(0.3 * k);  // keeps the pole swinging
      ASSERT_FALSE(task.step(action, obs).terminated) << task_name(kind);
      for (int i = 0; i < 2; ++i) {
        const double finite_difference = (obs[kPoleX + i] - previous[kPoleX + i]) / dt;
        EXPECT_NEAR(finite_difference, 0.5 * (obs[kPoleVx + i] + previous[kPoleVx + i]), 0.01)
            << task_name(kind) << " step " << k;
        largest_speed = std::max(largest_speed, std::abs(obs[kPoleVx + i]));
      }
    }
    EXPECT_GT(largest_speed, 0.1) << task_name(kind);  // the pole moved: the check had something to check
  }
}

// §5.3's sensing on the pole tasks: the quadcopter's position estimate wanders and the whole
// observation — the pole's too — is `latency` old.
TEST(PoleTasks, SensingDelaysThePoleAndOffsetsTheQuadcopterPosition) {
  for (TaskKind kind : {TaskKind::kPole, TaskKind::kPoleFree}) {
    TaskConfig sensed = pole_config(kind);
    sensed.sensing.position_sigma_m = 0.05;
    sensed.sensing.latency_s = 0.1;  // two control periods
    QuadTask truth(pole_config(kind)), estimate(sensed);
    std::vector<double> true_obs(12), obs(12);
    std::vector<std::vector<double>> history;
    truth.reset(4, true_obs);
    estimate.reset(4, obs);
    history.push_back(true_obs);
    for (int k = 0; k < 10; ++k) {
      const double action[2] = {0.3, -0.2};
      truth.step(action, true_obs);
      estimate.step(action, obs);
      history.push_back(true_obs);
    }
    const std::vector<double>& delayed = history[history.size() - 3];
    for (int i = kPoleX; i < 12; ++i) EXPECT_DOUBLE_EQ(obs[i], delayed[i]) << task_name(kind) << " entry " << i;
    EXPECT_GT(std::abs(obs[kObsX] - delayed[kObsX]), 1e-4) << task_name(kind);
  }
}

}  // namespace
}  // namespace quadcrl::sim
