#include "sim/cartpole/cartpole.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace quadcrl::sim {
namespace {

TEST(CartPole, SmallAngleDynamicsFollowTheLinearisedEquations) {
  // Linearised at θ = 0 with no force: θ̈ = g θ (m_c + m_p) / (l (4/3 (m_c + m_p) − m_p)).
  const CartPoleConfig c;
  CartPole env(c);
  std::vector<double> before(4), after(4);
  for (std::uint64_t seed = 1; std::abs(before[2]) < 0.03; ++seed) env.reset(seed, before);  // a visible tilt
  const double none[1] = {0.0};
  after = before;
  env.step(none, after);
  const double total = c.cart_mass_kg + c.pole_mass_kg;
  const double expected = c.gravity_mps2 * before[2] * total / (c.pole_half_length_m * (4.0 / 3.0 * total - c.pole_mass_kg));
  const double measured = (after[3] - before[3]) / c.dt_s;
  EXPECT_NEAR(measured, expected, 0.01 * std::abs(expected));
  EXPECT_NEAR(after[2], before[2] + c.dt_s * before[3], 1e-15);  // Euler: θ advances with the old θ̇
}

TEST(CartPole, PushingRightAcceleratesTheCartRightAndTipsThePoleLeft) {
  CartPoleConfig c;
  c.reset_noise = 0.0;
  CartPole env(c);
  std::vector<double> obs(4);
  env.reset(1, obs);
  const double right[1] = {1.0};
  env.step(right, obs);
  env.step(right, obs);
  EXPECT_GT(obs[1], 0.0);  // ẋ
  EXPECT_LT(obs[3], 0.0);  // θ̇
}

TEST(CartPole, TerminatesBeyondTwelveDegreesAndTruncatesAtTheLimit) {
  CartPole env;
  std::vector<double> obs(4);
  env.reset(3, obs);
  const double right[1] = {1.0};
  StepResult r;
  int steps = 0;
  while (!r.terminated && steps < 1000) r = env.step(right, obs), ++steps;
  ASSERT_TRUE(r.terminated);
  EXPECT_GT(std::abs(obs[2]), 12.0 * 3.14159265358979323846 / 180.0 - 1e-9);
  EXPECT_EQ(r.reward, 0.0);

  CartPoleConfig short_episodes;
  short_episodes.max_episode_steps = 5;
  CartPole limited(short_episodes);
  limited.reset(3, obs);
  const double none[1] = {0.0};
  for (int k = 0; k < 5; ++k) r = limited.step(none, obs);
  EXPECT_TRUE(r.truncated);
  EXPECT_FALSE(r.terminated);
  EXPECT_EQ(r.reward, 1.0);
}

TEST(CartPole, DeterministicPerSeedAndRefusesNan) {
  CartPole a, b;
  std::vector<double> oa(4), ob(4);
  a.reset(9, oa);
  b.reset(9, ob);
  EXPECT_EQ(oa, ob);
  b.reset(10, ob);
  EXPECT_NE(oa, ob);
  const double nan[1] = {std::numeric_limits<double>::quiet_NaN()};
  EXPECT_THROW(a.step(nan, oa), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::sim
