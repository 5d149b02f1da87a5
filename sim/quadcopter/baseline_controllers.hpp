// Baseline controllers for the hover task (they read the first six observations: x, y,
// roll, pitch, ẋ, ẏ relative to the target), each producing desired accelerations [ẍ, ÿ]:
//   none    — zero command: level attitude at the held altitude, drifting with the wind;
//   pid     — an outer position PID (the thesis's "classical PID" of Table 3.1);
//   onboard — the AR.Drone's built-in hover mode: PI velocity hold on a velocity estimate
//             that drifts (a bias random walk, like optical-flow odometry), with no position
//             feedback, so position wanders (Table 3.1, "On-board Sensors").
#pragma once

#include <memory>
#include <random>
#include <string>

#include "sim/controller.hpp"

namespace quadcrl::sim {

// Tuned on the 40-s hover in 0.4 N wind (seeds 1–3): the PD part critically damped at
// ω = 4 rad/s, the integral just fast enough to cancel the wind within a second or two.
// Stiffer gains score a little better but leave less margin against the 20-Hz sampling and
// the attitude loop's lag.
struct PositionPidGains {
  double kp_per_s2 = 16.0;
  double ki_per_s3 = 8.0;
  double kd_per_s = 8.0;
  double integral_limit_ms = 1.0;  // |∫e dt| clamp, m·s
};

struct OnboardHoverConfig {
  double velocity_gain_per_s = 2.0;
  double velocity_integral_gain_per_s2 = 1.5;
  double integral_limit_m = 1.5;
  double initial_bias_sigma_mps = 0.02;            // velocity-estimate bias at take-off
  double bias_random_walk_mps_per_sqrt_s = 0.004;  // its drift
};

class NoController final : public Controller {
 public:
  void reset(std::uint64_t) override {}
  void act(std::span<const double> observation, std::span<double> action) override;
};

class PositionPid final : public Controller {
 public:
  PositionPid(double control_period_s, const PositionPidGains& gains = {});
  void reset(std::uint64_t seed) override;
  void act(std::span<const double> observation, std::span<double> action) override;

 private:
  const double dt_s_;
  const PositionPidGains gains_;
  double integral_[2] = {0.0, 0.0};
};

class OnboardHover final : public Controller {
 public:
  OnboardHover(double control_period_s, const OnboardHoverConfig& config = {});
  void reset(std::uint64_t seed) override;
  void act(std::span<const double> observation, std::span<double> action) override;

 private:
  const double dt_s_;
  const OnboardHoverConfig config_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  double bias_mps_[2] = {0.0, 0.0};
  double integral_[2] = {0.0, 0.0};
};

// "KP,KI,KD"; throws std::invalid_argument unless three numbers in [0, 1000].
PositionPidGains parse_pid_gains(const std::string& text);
// "none" | "pid" | "pid:KP,KI,KD" | "onboard"; throws std::invalid_argument listing them otherwise.
std::unique_ptr<Controller> make_baseline_controller(const std::string& name, double control_period_s);

}  // namespace quadcrl::sim
