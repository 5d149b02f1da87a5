#include "sim/quadcopter/disturbance.hpp"

#include <cmath>
#include <stdexcept>

namespace quadcrl::sim {

void DisturbanceConfig::validate() const {
  if (!wind_force_n.allFinite()) throw std::invalid_argument("wind force must be finite");
  if (!std::isfinite(gust_sigma_n) || gust_sigma_n < 0.0) throw std::invalid_argument("gust sigma must be finite and >= 0");
  if (!std::isfinite(gust_time_constant_s) || gust_time_constant_s <= 0.0)
    throw std::invalid_argument("gust time constant must be finite and > 0");
  if (!std::isfinite(actuator_noise) || actuator_noise < 0.0 || actuator_noise >= 1.0)
    throw std::invalid_argument("actuator noise must be in [0, 1)");
}

Disturbance::Disturbance(const DisturbanceConfig& config) : config_(config) {
  config.validate();
  reset(0);
}

void Disturbance::reset(std::uint64_t seed) {
  rng_.seed(seed);
  normal_.reset();
  gust_n_.setZero();
  if (config_.gust_sigma_n > 0.0) {
    for (int axis = 0; axis < (config_.gust_vertical ? 3 : 2); ++axis) gust_n_[axis] = config_.gust_sigma_n * normal_(rng_);
  }
}

Eigen::Vector3d Disturbance::next_force(double dt_s) {
  if (config_.gust_sigma_n > 0.0) {
    const double decay = std::exp(-dt_s / config_.gust_time_constant_s);
    const double kick = config_.gust_sigma_n * std::sqrt(1.0 - decay * decay);
    for (int axis = 0; axis < (config_.gust_vertical ? 3 : 2); ++axis)
      gust_n_[axis] = decay * gust_n_[axis] + kick * normal_(rng_);
  }
  return config_.wind_force_n + gust_n_;
}

void Disturbance::perturb(RotorSpeeds& motor_command) {
  if (config_.actuator_noise <= 0.0) return;
  for (double& w : motor_command) w *= 1.0 + config_.actuator_noise * normal_(rng_);
}

}  // namespace quadcrl::sim
