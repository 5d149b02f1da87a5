// The quadcopter tasks of thesis chapter 5 behind the Env interface:
//   hover     — 8-D observation (x, y, roll, pitch relative to the target, and their rates),
//               reward −(‖Γ_err‖² + 0.01‖Γ̇‖²), −1000 on a terminal state;
//   pole      — an inverted pole on a universal joint; 12-D observation adding the pole's
//               position and velocity relative to the body; reward 20 − (0.01‖P‖² + 0.005‖Γ̇‖²),
//               −2000 on a terminal state, which includes the pole's top below 0.8 m;
//   pole-free — the same pole standing free on a platform, held by contact and friction.
// Actions are the desired accelerations [ẍ, ÿ] of FlightController interface (a), clipped to
// ±max_task_acceleration_mps2 (≈ 2.63 m/s², a 15° tilt). Altitude and heading are held.
// With CommandInterface::kDrone the action is instead the AR.Drone command [roll, pitch,
// yaw rate, vertical speed] in [−1, 1] (interface (b), chapter 3's pilot and SOIAM), nothing
// is held, and the observation gains the altitude above the target altitude, the climb rate
// and the heading error (3 more values at its end).
// The target can move during an episode (set_target: waypoints).
//
// TaskConfig (constant) vs QuadTask (per-environment state), as mjModel vs mjData.
// One QuadTask per environment, created after any fork; not thread-safe; step() does not
// allocate.
#pragma once

#include <cstdint>
#include <memory>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "sim/env.hpp"
#include "sim/quadcopter/disturbance.hpp"
#include "sim/quadcopter/flight_controller.hpp"
#include "sim/quadcopter/ode_quad.hpp"
#include "sim/quadcopter/quad_params.hpp"
#include "sim/quadcopter/quad_physics.hpp"

namespace quadcrl::sim {

enum class TaskKind { kHover, kPole, kPoleFree };
enum class PhysicsBackend { kOde, kCvode };
enum class CommandInterface { kAcceleration, kDrone };

// The hover task's observation with the drone interface: the 8 values of the hover task,
// then the altitude above the target altitude (m), the climb rate (m/s) and the heading
// error (rad). What the pilots and SOIAM read.
inline constexpr int kDroneAltitude = 8, kDroneClimbRate = 9, kDroneHeading = 10, kDroneObservationSize = 11;

// Parses "hover" | "pole" | "pole-free" and "ode" | "cvode"; throws std::invalid_argument
// listing the valid names otherwise.
TaskKind parse_task_kind(const std::string& name);
PhysicsBackend parse_physics_backend(const std::string& name);
std::string task_name(TaskKind kind);

// Standard deviations of the Gaussian noise added to the initial state at reset().
struct InitialNoise {
  double position_m = 0.02;
  double velocity_mps = 0.02;
  double attitude_rad = 0.01;  // roll and pitch
  double body_rate_radps = 0.01;
  double pole_tilt_rad = 0.05;  // about each body axis
};

// The state estimate a controller sees instead of the true state (off by default). Chapter
// 3's AR.Drone was localised by PTAM fused with its IMU in an EKF: a position estimate whose
// error wanders slowly (an Ornstein–Uhlenbeck process per axis), a noisy velocity, and an
// estimate that is `latency_s` old when the command goes out. Rewards, terminal states and
// flight metrics always use the true state.
struct SensingConfig {
  double position_sigma_m = 0.0;          // stationary σ of the position error, per axis
  double position_time_constant_s = 1.0;  // its correlation time
  double position_smoothing_s = 0.0;      // a first-order low-pass on it (the EKF's smoothing; 0: none)
  double velocity_sigma_mps = 0.0;        // white noise on the velocities, per axis and step
  double latency_s = 0.0;                 // rounded to whole control periods, at most 2 s
  bool enabled() const { return position_sigma_m > 0 || velocity_sigma_mps > 0 || latency_s > 0; }
};

struct TaskConfig {
  TaskKind kind = TaskKind::kHover;
  PhysicsBackend physics = PhysicsBackend::kOde;  // CVODE: hover only
  CommandInterface command = CommandInterface::kAcceleration;
  double physics_rate_hz = 500.0;
  double control_rate_hz = 20.0;  // must divide physics_rate_hz
  double episode_s = 40.0;

  double target_x_m = 0.0;  // hover target (altitude: controller.target_altitude_m)
  double target_y_m = 0.0;
  double start_x_m = 0.0;  // initial position, before noise
  double start_y_m = 0.0;
  double area_half_width_m = 2.5;              // the 5 × 5 m square around the target
  double crash_altitude_m = 0.1;               // below this the quadcopter has hit the ground
  double max_tilt_rad = std::numbers::pi / 2;  // beyond this it has tipped over
  double pole_min_top_height_m = 0.8;          // pole tasks: top relative to the body

  InitialNoise initial_noise;
  SensingConfig sensing;
  DisturbanceConfig disturbance;
  QuadParams quad;
  FlightControllerConfig controller;
  PoleParams pole;

  int substeps_per_step() const;
  // Throws std::invalid_argument naming the first bad field, including those of the
  // nested configurations.
  void validate() const;
};

class QuadTask final : public Env {
 public:
  explicit QuadTask(const TaskConfig& config);  // validates config

  const EnvSpec& spec() const override { return spec_; }
  void reset(std::uint64_t seed, std::span<double> observation) override;
  StepResult step(std::span<const double> action, std::span<double> observation) override;

  const TaskConfig& config() const { return config_; }
  // Moves the target (reset() restores the config's); observe() or the next step shows it.
  void set_target(double x_m, double y_m, double altitude_m);
  // Writes the current observation (as reset() and step() do).
  void observe(std::span<double> observation);
  struct Target {
    double x_m, y_m, altitude_m;
  };
  const Target& target() const { return target_; }
  const QuadState& quad_state() const { return physics_->state(); }
  std::optional<PoleState> pole_state() const;
  // Episodes whose physics produced a non-finite state since construction (each ended as
  // terminated); a well-posed configuration keeps this at zero.
  std::int64_t diverged_episodes() const { return diverged_episodes_; }

 private:
  void write_observation(std::span<double> observation) const;
  // With sensing: the true observation becomes an estimate (advance: a new one is taken
  // and the errors move on; otherwise the newest is re-read, e.g. after a target change).
  void sense(std::span<double> observation, bool advance);
  double reward(bool terminal) const;
  StepInfo classify() const;

  const TaskConfig config_;
  const EnvSpec spec_;
  std::unique_ptr<QuadPhysics> physics_;
  OdeQuad* ode_ = nullptr;  // physics_ when it is ODE (pole tasks need the pole's state)
  FlightController controller_;
  Disturbance disturbance_;
  std::mt19937_64 reset_rng_;
  double physics_dt_s_;
  Target target_;
  // Sensing state: estimates stored with absolute positions (target added back), so that
  // a target change during the latency applies at once.
  int latency_steps_ = 0;
  std::vector<double> estimates_;  // (latency_steps_ + 1) × observation_size ring
  std::int64_t estimates_taken_ = 0;
  Eigen::Vector3d wander_m_ = Eigen::Vector3d::Zero();          // the OU process
  Eigen::Vector3d position_error_m_ = Eigen::Vector3d::Zero();  // it, low-passed
  std::mt19937_64 sensing_rng_;
  std::int64_t elapsed_steps_ = 0;
  bool episode_diverged_ = false;
  std::int64_t diverged_episodes_ = 0;
};

}  // namespace quadcrl::sim
