// The thesis's "disruptive space": a constant wind force plus Ornstein–Uhlenbeck gusts on
// the quadcopter, multiplicative noise on the motor commands, and noise on the initial state.
// Every source is off by default and all of them draw from one generator seeded per episode,
// so a seed and a configuration fix the whole trajectory.
//
// One instance per environment; not thread-safe; nothing allocates after construction.
#pragma once

#include <cstdint>
#include <random>

#include <Eigen/Core>

#include "sim/quadcopter/rotor_model.hpp"

namespace quadcrl::sim {

struct DisturbanceConfig {
  Eigen::Vector3d wind_force_n = Eigen::Vector3d::Zero();  // constant, world axes
  double gust_sigma_n = 0.0;                               // stationary standard deviation of each gust axis
  double gust_time_constant_s = 1.0;                       // correlation time of the gusts
  bool gust_vertical = false;                              // gusts act on z too (horizontal only by default)
  double actuator_noise = 0.0;                             // relative σ of each motor command, redrawn each substep

  void validate() const;  // throws std::invalid_argument naming the bad field
};

class Disturbance {
 public:
  explicit Disturbance(const DisturbanceConfig& config);

  // Restarts the gust process at a draw from its stationary distribution.
  void reset(std::uint64_t seed);

  // The external force for the next `dt_s` of physics; advances the gusts exactly
  // (the OU process discretised without error for any dt).
  Eigen::Vector3d next_force(double dt_s);

  // Applies actuator noise to a motor command (no-op when the noise is 0).
  void perturb(RotorSpeeds& motor_command);

  const DisturbanceConfig& config() const { return config_; }

 private:
  const DisturbanceConfig config_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  Eigen::Vector3d gust_n_ = Eigen::Vector3d::Zero();
};

}  // namespace quadcrl::sim
