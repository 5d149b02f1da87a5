#include "sim/quadcopter/baseline_controllers.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "sim/csv.hpp"

namespace quadcrl::sim {

namespace {

constexpr int kX = 0, kVx = 4;  // observation layout of the hover task

}  // namespace

void NoController::act(std::span<const double>, std::span<double> action) { std::fill(action.begin(), action.end(), 0.0); }

PositionPid::PositionPid(double control_period_s, const PositionPidGains& gains) : dt_s_(control_period_s), gains_(gains) {}

void PositionPid::reset(std::uint64_t) { integral_[0] = integral_[1] = 0.0; }

void PositionPid::act(std::span<const double> o, std::span<double> action) {
  for (int axis = 0; axis < 2; ++axis) {
    const double error = -o[kX + axis];
    integral_[axis] = std::clamp(integral_[axis] + error * dt_s_, -gains_.integral_limit_ms, gains_.integral_limit_ms);
    action[axis] = gains_.kp_per_s2 * error + gains_.ki_per_s3 * integral_[axis] - gains_.kd_per_s * o[kVx + axis];
  }
}

OnboardHover::OnboardHover(double control_period_s, const OnboardHoverConfig& config)
    : dt_s_(control_period_s), config_(config) {}

void OnboardHover::reset(std::uint64_t seed) {
  rng_.seed(seed ^ 0x6f6e626f617264ULL);  // its own stream, apart from the task's
  normal_.reset();
  for (int axis = 0; axis < 2; ++axis) {
    bias_mps_[axis] = config_.initial_bias_sigma_mps * normal_(rng_);
    integral_[axis] = 0.0;
  }
}

void OnboardHover::act(std::span<const double> o, std::span<double> action) {
  const double walk = config_.bias_random_walk_mps_per_sqrt_s * std::sqrt(dt_s_);
  for (int axis = 0; axis < 2; ++axis) {
    bias_mps_[axis] += walk * normal_(rng_);
    const double velocity_estimate = o[kVx + axis] + bias_mps_[axis];
    integral_[axis] =
        std::clamp(integral_[axis] + velocity_estimate * dt_s_, -config_.integral_limit_m, config_.integral_limit_m);
    action[axis] = -config_.velocity_gain_per_s * velocity_estimate - config_.velocity_integral_gain_per_s2 * integral_[axis];
  }
}

PositionPidGains parse_pid_gains(const std::string& text) {
  std::vector<double> v;
  for (const std::string& field : split_fields(text)) {
    v.push_back(parse_finite(field, "pid gain"));
    if (v.back() < 0 || v.back() > 1000)
      throw std::invalid_argument("pid gains '" + text + "': each of KP,KI,KD must be in [0, 1000]");
  }
  if (v.size() != 3) throw std::invalid_argument("pid gains '" + text + "': expected KP,KI,KD");
  PositionPidGains g;
  g.kp_per_s2 = v[0];
  g.ki_per_s3 = v[1];
  g.kd_per_s = v[2];
  return g;
}

std::unique_ptr<Controller> make_baseline_controller(const std::string& name, double control_period_s) {
  if (name == "none") return std::make_unique<NoController>();
  if (name == "pid") return std::make_unique<PositionPid>(control_period_s);
  if (name.rfind("pid:", 0) == 0) return std::make_unique<PositionPid>(control_period_s, parse_pid_gains(name.substr(4)));
  if (name == "onboard") return std::make_unique<OnboardHover>(control_period_s);
  throw std::invalid_argument("unknown controller '" + name + "' (expected none, pid, pid:KP,KI,KD or onboard)");
}

}  // namespace quadcrl::sim
