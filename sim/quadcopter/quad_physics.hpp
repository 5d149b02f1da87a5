// The physics backend of a quadcopter task: integrates the rigid body under the rotors'
// wrench, drag and an external force. Two implementations: OdeQuad (the simulator) and
// CvodeQuad (the reference that checks it).
//
// One instance per environment; not thread-safe. step() does not allocate.
#pragma once

#include <Eigen/Core>

#include "sim/quadcopter/quad_state.hpp"
#include "sim/quadcopter/rotor_model.hpp"

namespace quadcrl::sim {

class QuadPhysics {
 public:
  virtual ~QuadPhysics() = default;

  // Places the quadcopter in `state` (rotor speeds included) and clears accumulated forces.
  virtual void reset(const QuadState& state) = 0;

  // Advances `dt_s` seconds with `motor_command` held and `external_force_n` (world axes,
  // at the centre of mass) acting, e.g. wind. The motors follow their first-order lag.
  virtual void step(const RotorSpeeds& motor_command, const Eigen::Vector3d& external_force_n, double dt_s) = 0;

  // State after the last step (or reset).
  virtual const QuadState& state() const = 0;
};

}  // namespace quadcrl::sim
