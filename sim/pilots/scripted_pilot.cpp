#include "sim/pilots/scripted_pilot.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace quadcrl::sim {

namespace {

constexpr int kX = 0, kVx = 4;  // the hover observation (sim/quadcopter/quad_task.hpp)
constexpr double kGravity_mps2 = 9.81;

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("ScriptedPilotConfig.") + what);
}

}  // namespace

PilotPlane parse_pilot_plane(const std::string& name) {
  if (name == "xy") return PilotPlane::kXy;
  if (name == "z") return PilotPlane::kZ;
  if (name == "both") return PilotPlane::kBoth;
  throw std::invalid_argument("unknown plane '" + name + "' (expected xy, z or both)");
}

void ScriptedPilotConfig::validate() const {
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  require(in(position_gain_per_s2, 0, 100) && in(velocity_gain_per_s, 0, 100) && in(integral_gain_per_s3, 0, 100) &&
              in(integral_limit_ms, 0, 100) && in(altitude_gain_per_s, 0, 100) && in(heading_gain, 0, 100),
          "gains must be in [0, 100]");
  require(in(reaction_delay_s, 0, 3), "reaction_delay_s must be in [0, 3]");
  require(in(dead_zone, 0, 0.9) && in(resolution, 0, 1) && in(noise, 0, 1), "dead_zone, resolution and noise out of range");
  require(in(overshoot_rate_per_s, 0, 10) && in(overshoot_s, 0, 10) && in(overshoot_gain, 0, 10), "overshoot out of range");
  require(in(drone_max_tilt_rad, 1e-3, 1.5) && in(drone_max_vertical_speed_mps, 1e-3, 10), "drone limits out of range");
}

ScriptedPilot::ScriptedPilot(double control_period_s, PilotPlane plane, const ScriptedPilotConfig& config)
    : dt_s_(control_period_s),
      plane_(plane),
      config_((config.validate(), config)),
      delay_steps_(static_cast<int>(std::lround(config.reaction_delay_s / control_period_s))) {
  if (!(control_period_s > 0)) throw std::invalid_argument("ScriptedPilot: control period must be > 0");
  if (delay_steps_ > kMaxDelaySteps) throw std::invalid_argument("ScriptedPilot: reaction delay exceeds 64 control steps");
}

void ScriptedPilot::reset(std::uint64_t seed) {
  rng_.seed(seed ^ 0x70696c6f74ULL);  // its own stream, apart from the task's
  normal_.reset();
  steps_ = 0;
  overshoot_left_s_ = 0.0;
  integral_ms_[0] = integral_ms_[1] = 0.0;
}

double ScriptedPilot::stick(double intended) {
  const double noisy = std::clamp(intended + config_.noise * normal_(rng_), -1.0, 1.0);
  const double stepped = config_.resolution > 0 ? std::round(noisy / config_.resolution) * config_.resolution : noisy;
  return std::abs(stepped) < config_.dead_zone ? 0.0 : stepped;
}

void ScriptedPilot::act(std::span<const double> o, std::span<double> action) {
  if (o.size() != static_cast<std::size_t>(kObserved) || action.size() != 4)
    throw std::invalid_argument("ScriptedPilot: needs the drone-interface observation (11 values) and 4 actions");
  Observation& now = seen_[steps_ % (kMaxDelaySteps + 1)];
  std::copy_n(o.begin(), kObserved, now.begin());
  // Until the delay has passed it sees the first observation.
  const std::int64_t seen_step = std::max<std::int64_t>(0, steps_ - delay_steps_);
  const Observation& s = seen_[seen_step % (kMaxDelaySteps + 1)];
  ++steps_;

  if (overshoot_left_s_ <= 0 && uniform_(rng_) < config_.overshoot_rate_per_s * dt_s_) overshoot_left_s_ = config_.overshoot_s;
  const double gain = overshoot_left_s_ > 0 ? config_.overshoot_gain : 1.0;
  overshoot_left_s_ -= dt_s_;

  const auto tilt_for = [&](int axis) {
    double& integral = integral_ms_[axis];
    integral = std::clamp(integral + s[kX + axis] * dt_s_, -config_.integral_limit_ms, config_.integral_limit_ms);
    const double a = -config_.position_gain_per_s2 * s[kX + axis] - config_.velocity_gain_per_s * s[kVx + axis] -
                     config_.integral_gain_per_s3 * integral;
    return gain * std::atan(a / kGravity_mps2) / config_.drone_max_tilt_rad;
  };
  // The sticks of the plane not flown rest untouched.
  const bool xy = plane_ != PilotPlane::kZ, z = plane_ != PilotPlane::kXy;
  action[0] = xy ? stick(tilt_for(1)) : 0.0;                                    // roll > 0 flies towards +y
  action[1] = xy ? stick(-tilt_for(0)) : 0.0;                                   // pitch < 0 flies towards +x
  action[2] = std::clamp(-config_.heading_gain * s[kDroneHeading], -1.0, 1.0);  // the pilot's thumb holds the nose
  action[3] = z ? stick(gain * -config_.altitude_gain_per_s * s[kDroneAltitude] / config_.drone_max_vertical_speed_mps) : 0.0;
}

}  // namespace quadcrl::sim
