#include "sim/quadcopter/rotor_model.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace quadcrl::sim {

RotorModel::RotorModel(const QuadParams& params) : params_(params), k_f_(params.thrust_coefficient()) {
  // Rows: collective thrust, roll torque (-Σ y T), pitch torque (Σ x T), yaw torque (Σ s k_m/k_f T).
  Eigen::Matrix4d allocation;
  for (int i = 0; i < kRotorCount; ++i) {
    const auto [x, y] = params.rotor_xy_m[i];
    allocation.col(i) << 1.0, -y, x, params.rotor_spin[i] * params.torque_to_thrust_m;
  }
  rotor_thrust_from_wrench_ = allocation.inverse();
}

RotorSpeeds RotorModel::mix(double thrust_n, const Eigen::Vector3d& torque_nm) const {
  const Eigen::Vector4d thrust =
      rotor_thrust_from_wrench_ * Eigen::Vector4d(thrust_n, torque_nm.x(), torque_nm.y(), torque_nm.z());
  const double t_min = k_f_ * params_.min_rotor_speed_radps * params_.min_rotor_speed_radps;
  const double t_max = params_.max_rotor_thrust_n();
  RotorSpeeds speed;
  for (int i = 0; i < kRotorCount; ++i) speed[i] = std::sqrt(std::clamp(thrust[i], t_min, t_max) / k_f_);
  return speed;
}

BodyWrench RotorModel::wrench(const RotorSpeeds& speed) const {
  BodyWrench w;
  for (int i = 0; i < kRotorCount; ++i) {
    const double thrust = k_f_ * speed[i] * speed[i];
    const auto [x, y] = params_.rotor_xy_m[i];
    // r × (0, 0, -T) for r = (x, y, 0).
    w.force_n.z() -= thrust;
    w.torque_nm.x() -= y * thrust;
    w.torque_nm.y() += x * thrust;
    w.torque_nm.z() += params_.rotor_spin[i] * params_.torque_to_thrust_m * thrust;
  }
  return w;
}

void RotorModel::advance_motors(RotorSpeeds& speed, const RotorSpeeds& command, double dt_s) const {
  const double decay = std::exp(-dt_s / params_.motor_time_constant_s);
  for (int i = 0; i < kRotorCount; ++i) speed[i] = command[i] + (speed[i] - command[i]) * decay;
}

RotorSpeeds RotorModel::motor_acceleration(const RotorSpeeds& speed, const RotorSpeeds& command) const {
  RotorSpeeds rate;
  for (int i = 0; i < kRotorCount; ++i) rate[i] = (command[i] - speed[i]) / params_.motor_time_constant_s;
  return rate;
}

RotorSpeeds RotorModel::clip(RotorSpeeds command) const {
  for (double& w : command) w = std::clamp(w, params_.min_rotor_speed_radps, params_.max_rotor_speed_radps);
  return command;
}

Eigen::Vector3d drag_force_world(const QuadParams& params, const Eigen::Matrix3d& body_to_world,
                                 const Eigen::Vector3d& velocity_mps) {
  const Eigen::Vector3d v_body = body_to_world.transpose() * velocity_mps;
  const Eigen::Vector3d c(params.drag_nspm[0], params.drag_nspm[1], params.drag_nspm[2]);
  return body_to_world * (-c.cwiseProduct(v_body));
}

Eigen::Vector3d drag_torque_body(const QuadParams& params, const Eigen::Vector3d& body_rate_radps) {
  return -params.rotational_drag_nmsprad * body_rate_radps;
}

}  // namespace quadcrl::sim
