// Rotors of the "x" frame: the mixer from wrench to motor speeds, the motors' first-order
// lag, and the wrench the spinning rotors put on the body. Both physics backends (ODE and
// the CVODE reference) call this same code, so they differ only in how they integrate.
//
// Immutable after construction; safe to share between threads.
#pragma once

#include <array>

#include <Eigen/Core>

#include "sim/quadcopter/quad_params.hpp"

namespace quadcrl::sim {

using RotorSpeeds = std::array<double, kRotorCount>;

// Force and torque in body axes about the centre of mass.
struct BodyWrench {
  Eigen::Vector3d force_n = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque_nm = Eigen::Vector3d::Zero();
};

class RotorModel {
 public:
  explicit RotorModel(const QuadParams& params);

  // Motor speed commands that produce collective thrust `thrust_n` (along -z_B) and body
  // torques `torque_nm`. Each rotor's thrust is clipped to what its speed limits allow, so a
  // saturated request is met only approximately.
  RotorSpeeds mix(double thrust_n, const Eigen::Vector3d& torque_nm) const;

  // Wrench of rotors turning at `speed`: thrust k_f ω² at each rotor position along -z_B,
  // and drag torque ±k_m ω² about z_B.
  BodyWrench wrench(const RotorSpeeds& speed) const;

  // Exact solution of the motor lag dω/dt = (ω_cmd - ω)/τ over `dt_s` with ω_cmd held.
  void advance_motors(RotorSpeeds& speed, const RotorSpeeds& command, double dt_s) const;
  // dω/dt of the same lag, for integrators that carry ω as a state.
  RotorSpeeds motor_acceleration(const RotorSpeeds& speed, const RotorSpeeds& command) const;

  RotorSpeeds clip(RotorSpeeds command) const;
  double thrust_coefficient() const { return k_f_; }

 private:
  const QuadParams params_;
  double k_f_;
  Eigen::Matrix4d rotor_thrust_from_wrench_;  // inverse of the x-frame allocation matrix
};

// Aerodynamic drag in world axes on a body moving at `velocity_mps` (world) with attitude
// `body_to_world`: linear per body axis.
Eigen::Vector3d drag_force_world(const QuadParams& params, const Eigen::Matrix3d& body_to_world,
                                 const Eigen::Vector3d& velocity_mps);
Eigen::Vector3d drag_torque_body(const QuadParams& params, const Eigen::Vector3d& body_rate_radps);

}  // namespace quadcrl::sim
