// The scripted pilot of chapter 3's demonstrations (thesis §3.4.1): an expert position
// controller flying the AR.Drone command interface (TaskConfig::command = kDrone) with a
// human pilot's imperfections —
//   a reaction delay (it acts on what it saw `reaction_delay_s` ago),
//   a game pad: commands are quantised to the stick's resolution and a stick inside the dead
//     zone sends 0 (the pad's raw behaviour, before any calibration),
//   noisy hands (Gaussian noise on every stick), and
//   now and then an overshoot: for a while its commands are too strong.
// It flies one plane at a time, as the thesis's demonstrations were collected (XY with the
// vertical stick at rest, or Z with the right stick at rest); the heading is always held.
//
// Observation: the drone-interface hover layout of sim/quadcopter/quad_task.hpp (11 values).
// One instance per flight; reset() draws its imperfections from the seed; allocation-free.
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <string>

#include "sim/controller.hpp"
#include "sim/quadcopter/quad_task.hpp"

namespace quadcrl::sim {

enum class PilotPlane { kXy, kZ, kBoth };
// "xy" | "z" | "both"; throws std::invalid_argument otherwise.
PilotPlane parse_pilot_plane(const std::string& name);

struct ScriptedPilotConfig {
  double position_gain_per_s2 = 2.0;  // the expert's desired acceleration per m of error
  double velocity_gain_per_s = 2.0;   // … and per m/s of velocity
  double integral_gain_per_s3 = 0.0;  // … and per m·s of error (trimming against a steady wind)
  double integral_limit_ms = 2.0;     // |∫e dt| clamp, m·s
  double altitude_gain_per_s = 1.2;   // climb-rate command per m of altitude error
  double heading_gain = 1.0;          // yaw-rate command per rad of heading error
  double reaction_delay_s = 0.2;
  double dead_zone = 0.05;                                            // |stick| below this sends 0
  double resolution = 1.0 / 128;                                      // the stick's step
  double noise = 0.03;                                                // σ of the hands' noise, per stick
  double overshoot_rate_per_s = 0.1;                                  // how often an overshoot starts
  double overshoot_s = 0.6;                                           // how long it lasts
  double overshoot_gain = 1.8;                                        // how much too strong it is
  double drone_max_tilt_rad = 12.0 * 3.14159265358979323846 / 180.0;  // of the command interface
  double drone_max_vertical_speed_mps = 0.7;
  void validate() const;  // throws std::invalid_argument naming the field
};

class ScriptedPilot final : public Controller {
 public:
  ScriptedPilot(double control_period_s, PilotPlane plane, const ScriptedPilotConfig& config = {});

  void reset(std::uint64_t seed) override;
  // Writes [roll, pitch, yaw rate, vertical speed] in [−1, 1].
  void act(std::span<const double> observation, std::span<double> action) override;

  const ScriptedPilotConfig& config() const { return config_; }

 private:
  static constexpr int kMaxDelaySteps = 64;
  static constexpr int kObserved = kDroneObservationSize;
  using Observation = std::array<double, kObserved>;

  double stick(double intended);  // the pad between intention and command

  const double dt_s_;
  const PilotPlane plane_;
  const ScriptedPilotConfig config_;
  const int delay_steps_;
  std::array<Observation, kMaxDelaySteps + 1> seen_{};  // ring buffer of observations
  std::int64_t steps_ = 0;
  double overshoot_left_s_ = 0.0;
  double integral_ms_[2] = {0.0, 0.0};
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
};

}  // namespace quadcrl::sim
