#include "sim/quadcopter/flight_controller.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace quadcrl::sim {

namespace {

void require_positive(double v, const char* field) {
  if (!std::isfinite(v) || v <= 0.0)
    throw std::invalid_argument(std::string("FlightControllerConfig.") + field + " must be finite and > 0");
}

void require_gains(const PidGains& g, const char* field) {
  for (double v : {g.kp, g.ki, g.kd, g.integral_limit})
    if (!std::isfinite(v) || v < 0.0)
      throw std::invalid_argument(std::string("FlightControllerConfig.") + field + " gains must be finite and >= 0");
}

}  // namespace

void FlightControllerConfig::validate() const {
  if (!std::isfinite(target_altitude_m) || target_altitude_m <= 0.0)
    throw std::invalid_argument("FlightControllerConfig.target_altitude_m must be finite and > 0 (above ground)");
  if (!std::isfinite(payload_kg) || payload_kg < 0.0)
    throw std::invalid_argument("FlightControllerConfig.payload_kg must be finite and >= 0");
  if (!std::isfinite(heading_rad)) throw std::invalid_argument("FlightControllerConfig.heading_rad must be finite");
  if (!(max_tilt_rad > 0.0 && max_tilt_rad < std::numbers::pi / 2))
    throw std::invalid_argument("FlightControllerConfig.max_tilt_rad must be in (0, π/2)");
  require_gains(altitude, "altitude");
  require_positive(vertical_speed_gain_per_s, "vertical_speed_gain_per_s");
  require_positive(attitude_gain_per_s, "attitude_gain_per_s");
  require_positive(yaw_gain_per_s, "yaw_gain_per_s");
  require_positive(rate_gain_per_s, "rate_gain_per_s");
  require_positive(max_yaw_rate_radps, "max_yaw_rate_radps");
  require_positive(drone_max_tilt_rad, "drone_max_tilt_rad");
  require_positive(drone_max_yaw_rate_radps, "drone_max_yaw_rate_radps");
  require_positive(drone_max_vertical_speed_mps, "drone_max_vertical_speed_mps");
  require_positive(drone_attitude_time_constant_s, "drone_attitude_time_constant_s");
}

double max_task_acceleration_mps2(const QuadParams& params) {
  return params.gravity_mps2 * std::tan(15.0 * std::numbers::pi / 180.0);
}

FlightController::FlightController(const QuadParams& params, const FlightControllerConfig& config)
    : params_(params),
      config_(config),
      rotors_(params),
      heading_rad_(config.heading_rad),
      target_altitude_m_(config.target_altitude_m) {
  params.validate();
  config.validate();
}

void FlightController::reset() {
  heading_rad_ = config_.heading_rad;
  target_altitude_m_ = config_.target_altitude_m;
  altitude_integral_ = 0.0;
  filtered_roll_rad_ = 0.0;
  filtered_pitch_rad_ = 0.0;
}

RotorSpeeds FlightController::motor_commands(const QuadState& state, const AccelCommand& command, double dt_s) {
  const EulerAngles euler = euler_from_rotation(state.attitude.toRotationMatrix());

  const double z_error = -target_altitude_m_ - state.position_m.z();
  const PidGains& g = config_.altitude;
  altitude_integral_ = std::clamp(altitude_integral_ + z_error * dt_s, -g.integral_limit, g.integral_limit);
  const double az_des = g.kp * z_error + g.ki * altitude_integral_ - g.kd * state.velocity_mps.z();

  // Horizontal acceleration in the heading frame; the tilt that gives it at constant
  // altitude: ẍ_f = -g tan θ, ẏ_r = g tan φ / cos θ.
  const double c = std::cos(euler.yaw_rad), s = std::sin(euler.yaw_rad);
  const double a_forward = c * command.ax_mps2 + s * command.ay_mps2;
  const double a_right = -s * command.ax_mps2 + c * command.ay_mps2;
  const double gravity = params_.gravity_mps2;
  const double pitch_des = std::clamp(std::atan(-a_forward / gravity), -config_.max_tilt_rad, config_.max_tilt_rad);
  const double roll_des =
      std::clamp(std::atan(a_right * std::cos(pitch_des) / gravity), -config_.max_tilt_rad, config_.max_tilt_rad);

  const double yaw_rate_des = std::clamp(config_.yaw_gain_per_s * wrap_angle(heading_rad_ - euler.yaw_rad),
                                         -config_.max_yaw_rate_radps, config_.max_yaw_rate_radps);
  return attitude_to_motors(state, euler, roll_des, pitch_des, yaw_rate_des, az_des);
}

RotorSpeeds FlightController::motor_commands(const QuadState& state, const DroneCommand& command, double dt_s) {
  const EulerAngles euler = euler_from_rotation(state.attitude.toRotationMatrix());
  const double alpha = 1.0 - std::exp(-dt_s / config_.drone_attitude_time_constant_s);
  filtered_roll_rad_ += alpha * (std::clamp(command.roll, -1.0, 1.0) * config_.drone_max_tilt_rad - filtered_roll_rad_);
  filtered_pitch_rad_ += alpha * (std::clamp(command.pitch, -1.0, 1.0) * config_.drone_max_tilt_rad - filtered_pitch_rad_);
  const double yaw_rate_des = std::clamp(command.yaw_rate, -1.0, 1.0) * config_.drone_max_yaw_rate_radps;
  const double vz_des = -std::clamp(command.vertical_speed, -1.0, 1.0) * config_.drone_max_vertical_speed_mps;
  const double az_des = config_.vertical_speed_gain_per_s * (vz_des - state.velocity_mps.z());
  return attitude_to_motors(state, euler, filtered_roll_rad_, filtered_pitch_rad_, yaw_rate_des, az_des);
}

RotorSpeeds FlightController::attitude_to_motors(const QuadState& state, const EulerAngles& euler, double roll_des,
                                                 double pitch_des, double yaw_rate_des, double az_des_mps2) const {
  // Angle loop gives Euler-angle rates; the rate loop works on body rates.
  const Eigen::Vector3d euler_rates_des(config_.attitude_gain_per_s * (roll_des - euler.roll_rad),
                                        config_.attitude_gain_per_s * (pitch_des - euler.pitch_rad), yaw_rate_des);
  const Eigen::Vector3d rate_des = body_rates_from_euler_rates(euler, euler_rates_des);
  const Eigen::Vector3d& w = state.body_rate_radps;
  const Eigen::Vector3d inertia(params_.inertia_kgm2[0], params_.inertia_kgm2[1], params_.inertia_kgm2[2]);
  const Eigen::Vector3d angular_accel_des = config_.rate_gain_per_s * (rate_des - w);
  // Feed the gyroscopic term forward so the rate loop sees a decoupled double integrator.
  const Eigen::Vector3d torque = inertia.cwiseProduct(angular_accel_des) + w.cross(inertia.cwiseProduct(w));

  const double tilt_cos = std::max(std::cos(euler.roll_rad) * std::cos(euler.pitch_rad), 0.5);
  const double thrust = (params_.mass_kg + config_.payload_kg) * (params_.gravity_mps2 - az_des_mps2) / tilt_cos;
  return rotors_.mix(thrust, torque);
}

}  // namespace quadcrl::sim
