// The cart-pole of Barto, Sutton & Anderson (1983) — the 1-D inverted pendulum of thesis
// §4.6.1 — with a continuous force: our own implementation of the classic physics (Euler
// integration at τ = 0.02 s, the constants of the original paper).
//   observation: x (m), ẋ (m/s), θ (rad, 0 upright), θ̇ (rad/s)
//   action:      force fraction in [-1, 1] (× 10 N), clipped
//   reward:      +1 for every step that does not end the episode, 0 on the terminal step
//   terminal:    |θ| > 12° or |x| > 2.4 m; truncated at the episode limit (1,000 steps)
// Not thread-safe; step() does not allocate.
#pragma once

#include <random>

#include "sim/env.hpp"

namespace quadcrl::sim {

struct CartPoleConfig {
  double gravity_mps2 = 9.8;
  double cart_mass_kg = 1.0;
  double pole_mass_kg = 0.1;
  double pole_half_length_m = 0.5;
  double max_force_n = 10.0;
  double dt_s = 0.02;
  double max_angle_rad = 12.0 * 3.14159265358979323846 / 180.0;
  double max_position_m = 2.4;
  double reset_noise = 0.05;  // uniform ±, every state variable
  std::int64_t max_episode_steps = 1000;

  void validate() const;  // throws std::invalid_argument naming the field
};

class CartPole final : public Env {
 public:
  explicit CartPole(const CartPoleConfig& config = {});

  const EnvSpec& spec() const override { return spec_; }
  void reset(std::uint64_t seed, std::span<double> observation) override;
  StepResult step(std::span<const double> action, std::span<double> observation) override;

 private:
  const CartPoleConfig config_;
  const EnvSpec spec_;
  std::mt19937_64 rng_;
  double x_ = 0, x_dot_ = 0, theta_ = 0, theta_dot_ = 0;
  std::int64_t elapsed_steps_ = 0;
};

}  // namespace quadcrl::sim
