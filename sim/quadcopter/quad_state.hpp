// Per-instance state of one quadcopter, and the attitude conversions everything shares.
#pragma once

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "sim/quadcopter/quad_params.hpp"

namespace quadcrl::sim {

struct QuadState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();          // centre of mass, NED world
  Eigen::Vector3d velocity_mps = Eigen::Vector3d::Zero();        // NED world
  Eigen::Quaterniond attitude = Eigen::Quaterniond::Identity();  // rotates body → world
  Eigen::Vector3d body_rate_radps = Eigen::Vector3d::Zero();     // angular velocity, body axes
  std::array<double, kRotorCount> rotor_speed_radps{};           // actual (lagged) motor speeds
};

// ZYX Euler angles (roll φ about x, pitch θ about y, yaw ψ about z) of a body → world
// rotation, in radians.
struct EulerAngles {
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double yaw_rad = 0.0;
};

EulerAngles euler_from_rotation(const Eigen::Matrix3d& body_to_world);
Eigen::Quaterniond quaternion_from_euler(const EulerAngles& e);

// Rates of the Euler angles (φ̇, θ̇, ψ̇) from body angular velocity (p, q, r).
Eigen::Vector3d euler_rates_from_body_rates(const EulerAngles& e, const Eigen::Vector3d& pqr);
// Body angular velocity (p, q, r) from Euler-angle rates.
Eigen::Vector3d body_rates_from_euler_rates(const EulerAngles& e, const Eigen::Vector3d& rates);

// Wraps an angle into (-π, π].
double wrap_angle(double rad);

}  // namespace quadcrl::sim
