#include "sim/cartpole/cartpole.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace quadcrl::sim {

namespace {

EnvSpec cartpole_spec(const CartPoleConfig& c) {
  EnvSpec s;
  s.name = "cartpole";
  s.observation_size = 4;
  s.action_size = 1;
  s.action_low = {-1.0};
  s.action_high = {1.0};
  s.control_period_s = c.dt_s;
  s.max_episode_steps = c.max_episode_steps;
  return s;
}

}  // namespace

void CartPoleConfig::validate() const {
  auto positive = [](double v, const char* field) {
    if (!std::isfinite(v) || v <= 0.0)
      throw std::invalid_argument(std::string("CartPoleConfig.") + field + " must be finite and > 0");
  };
  positive(gravity_mps2, "gravity_mps2");
  positive(cart_mass_kg, "cart_mass_kg");
  positive(pole_mass_kg, "pole_mass_kg");
  positive(pole_half_length_m, "pole_half_length_m");
  positive(max_force_n, "max_force_n");
  positive(dt_s, "dt_s");
  positive(max_angle_rad, "max_angle_rad");
  positive(max_position_m, "max_position_m");
  if (!std::isfinite(reset_noise) || reset_noise < 0) throw std::invalid_argument("CartPoleConfig.reset_noise must be >= 0");
  if (max_episode_steps < 1) throw std::invalid_argument("CartPoleConfig.max_episode_steps must be >= 1");
}

CartPole::CartPole(const CartPoleConfig& config) : config_((config.validate(), config)), spec_(cartpole_spec(config)) {}

void CartPole::reset(std::uint64_t seed, std::span<double> observation) {
  if (observation.size() != 4) throw std::invalid_argument("cartpole: observation buffer must hold 4 values");
  rng_.seed(seed);
  std::uniform_real_distribution<double> u(-config_.reset_noise, config_.reset_noise);
  x_ = u(rng_);
  x_dot_ = u(rng_);
  theta_ = u(rng_);
  theta_dot_ = u(rng_);
  elapsed_steps_ = 0;
  observation[0] = x_;
  observation[1] = x_dot_;
  observation[2] = theta_;
  observation[3] = theta_dot_;
}

StepResult CartPole::step(std::span<const double> action, std::span<double> observation) {
  check_step_arguments(spec_, action, observation);
  const CartPoleConfig& c = config_;
  const double force = std::clamp(action[0], -1.0, 1.0) * c.max_force_n;
  // Barto et al. (1983), Eqs. 23–24, without friction.
  const double total_mass = c.cart_mass_kg + c.pole_mass_kg;
  const double pole_moment = c.pole_mass_kg * c.pole_half_length_m;
  const double cos_t = std::cos(theta_), sin_t = std::sin(theta_);
  const double temp = (force + pole_moment * theta_dot_ * theta_dot_ * sin_t) / total_mass;
  const double theta_acc = (c.gravity_mps2 * sin_t - cos_t * temp) /
                           (c.pole_half_length_m * (4.0 / 3.0 - c.pole_mass_kg * cos_t * cos_t / total_mass));
  const double x_acc = temp - pole_moment * theta_acc * cos_t / total_mass;
  x_ += c.dt_s * x_dot_;
  x_dot_ += c.dt_s * x_acc;
  theta_ += c.dt_s * theta_dot_;
  theta_dot_ += c.dt_s * theta_acc;
  ++elapsed_steps_;

  observation[0] = x_;
  observation[1] = x_dot_;
  observation[2] = theta_;
  observation[3] = theta_dot_;
  StepResult r;
  r.info.elapsed_steps = elapsed_steps_;
  r.info.time_s = elapsed_steps_ * c.dt_s;
  r.info.left_area = std::abs(x_) > c.max_position_m;
  r.info.pole_fell = std::abs(theta_) > c.max_angle_rad;
  r.terminated = r.info.left_area || r.info.pole_fell || !std::isfinite(theta_);
  r.truncated = !r.terminated && elapsed_steps_ >= c.max_episode_steps;
  r.reward = r.terminated ? 0.0 : 1.0;
  return r;
}

}  // namespace quadcrl::sim
