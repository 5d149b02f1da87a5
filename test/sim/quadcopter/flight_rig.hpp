// Test helpers: the flight controller driving a physics backend at the physics rate,
// without a task around it, and the hover task on the AR.Drone command interface.
#pragma once

#include <cmath>

#include "sim/quadcopter/flight_controller.hpp"
#include "sim/quadcopter/quad_physics.hpp"
#include "sim/quadcopter/quad_task.hpp"

namespace quadcrl::sim::testing {

inline constexpr double kPhysicsDt_s = 0.002;

// A quadcopter hovering at rest at `altitude_m`, rotors at hover speed.
inline QuadState hover_state(const QuadParams& params, double altitude_m = 5.1) {
  QuadState s;
  s.position_m = {0.0, 0.0, -altitude_m};
  s.rotor_speed_radps.fill(params.hover_rotor_speed_radps());
  return s;
}

// Flies `command` (an AccelCommand or a DroneCommand) for `seconds`; returns the steps taken.
template <class Command>
int fly_for(QuadPhysics& physics, FlightController& controller, const Command& command, double seconds) {
  const int steps = static_cast<int>(std::lround(seconds / kPhysicsDt_s));
  for (int k = 0; k < steps; ++k)
    physics.step(controller.motor_commands(physics.state(), command, kPhysicsDt_s), Eigen::Vector3d::Zero(), kPhysicsDt_s);
  return steps;
}

// The hover task flown through the AR.Drone's [roll, pitch, yaw rate, vertical speed].
inline TaskConfig drone_hover() {
  TaskConfig c;
  c.command = CommandInterface::kDrone;
  return c;
}

}  // namespace quadcrl::sim::testing
