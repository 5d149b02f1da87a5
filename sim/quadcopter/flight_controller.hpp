// The on-board flight controller: a PID cascade run at the physics rate that turns a
// high-level command into four motor speed commands through the x-frame mixer.
//
// Two command interfaces:
//  (a) AccelCommand — desired horizontal accelerations [ẍ, ÿ] (world frame) with altitude
//      held at `target_altitude_m` and heading at `heading_rad`: the RL tasks' action space;
//  (b) DroneCommand — the AR.Drone's own [roll, pitch, yaw-rate, vertical-speed] in [-1, 1]
//      as fractions of its limits: the interface a pilot used in thesis chapter 3.
//
// A FlightController carries integrator state, so one instance serves one quadcopter.
// Not thread-safe; allocation-free after construction.
#pragma once

#include <numbers>

#include "sim/quadcopter/quad_params.hpp"
#include "sim/quadcopter/quad_state.hpp"
#include "sim/quadcopter/rotor_model.hpp"

namespace quadcrl::sim {

struct AccelCommand {
  double ax_mps2 = 0.0;  // desired north acceleration
  double ay_mps2 = 0.0;  // desired east acceleration
};

// AR.Drone SDK conventions: roll > 0 tilts right, pitch > 0 raises the nose (so pitch < 0
// flies forward), yaw_rate > 0 turns right, vertical_speed > 0 climbs.
struct DroneCommand {
  double roll = 0.0;
  double pitch = 0.0;
  double yaw_rate = 0.0;
  double vertical_speed = 0.0;
};

struct PidGains {
  double kp = 0.0;
  double ki = 0.0;
  double kd = 0.0;
  double integral_limit = 0.0;  // |∫e dt| is clamped here (anti-windup)
};

struct FlightControllerConfig {
  double target_altitude_m = 5.1;                         // above ground (z = -altitude in NED)
  double payload_kg = 0.0;                                // carried mass the thrust feedforward adds (a pole)
  double heading_rad = 0.0;                               // nose along world x
  double max_tilt_rad = 20.0 * std::numbers::pi / 180.0;  // hard limit on commanded roll/pitch

  PidGains altitude{16.0, 4.0, 7.0, 1.0};  // z error (m) → vertical acceleration (m/s²)
  double vertical_speed_gain_per_s = 6.0;  // vertical-speed error → vertical acceleration
  double attitude_gain_per_s = 10.0;       // angle error → angle rate (roll, pitch)
  double yaw_gain_per_s = 3.0;             // heading error → yaw rate
  double rate_gain_per_s = 25.0;           // body-rate error → angular acceleration
  double max_yaw_rate_radps = 100.0 * std::numbers::pi / 180.0;

  // The AR.Drone command interface (b).
  double drone_max_tilt_rad = 12.0 * std::numbers::pi / 180.0;
  double drone_max_yaw_rate_radps = 100.0 * std::numbers::pi / 180.0;
  double drone_max_vertical_speed_mps = 0.7;
  // First-order shaping of the commanded tilt, so that the closed-loop attitude response to
  // a step settles like the AR.Drone's (63% after ≈ 0.12 s).
  double drone_attitude_time_constant_s = 0.01;

  // Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

class FlightController {
 public:
  FlightController(const QuadParams& params, const FlightControllerConfig& config);

  // Clears integrators and command filters; the heading target returns to the config's.
  void reset();
  // Changes the heading that interface (a) holds (a yaw step).
  void set_heading(double heading_rad) { heading_rad_ = heading_rad; }
  // Changes the altitude that interface (a) holds (a waypoint); reset() restores the config's.
  void set_target_altitude(double altitude_m) { target_altitude_m_ = altitude_m; }

  RotorSpeeds motor_commands(const QuadState& state, const AccelCommand& command, double dt_s);
  RotorSpeeds motor_commands(const QuadState& state, const DroneCommand& command, double dt_s);

  const FlightControllerConfig& config() const { return config_; }

 private:
  // Attitude (roll, pitch desired; yaw rate desired) and vertical acceleration → motors.
  RotorSpeeds attitude_to_motors(const QuadState& state, const EulerAngles& euler, double roll_des, double pitch_des,
                                 double yaw_rate_des, double az_des_mps2) const;

  const QuadParams params_;
  const FlightControllerConfig config_;
  const RotorModel rotors_;
  double heading_rad_;
  double target_altitude_m_;
  double altitude_integral_ = 0.0;
  double filtered_roll_rad_ = 0.0;
  double filtered_pitch_rad_ = 0.0;
};

// Largest |ẍ| or |ÿ| (m/s²) accepted by the hover and pole tasks: the acceleration that a
// 15° tilt gives at constant altitude, g·tan 15° ≈ 2.63 m/s².
double max_task_acceleration_mps2(const QuadParams& params);

}  // namespace quadcrl::sim
