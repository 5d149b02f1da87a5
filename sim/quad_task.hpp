// The quadcopter tasks of thesis chapter 5 behind the Env interface:
//   hover     — 8-D observation (x, y, roll, pitch relative to the target, and their rates),
//               reward −(‖Γ_err‖² + 0.01‖Γ̇‖²), −1000 on a terminal state;
//   pole      — an inverted pole on a universal joint; 12-D observation adding the pole's
//               position and velocity relative to the body; reward 20 − (0.01‖P‖² + 0.005‖Γ̇‖²),
//               −2000 on a terminal state, which includes the pole's top below 0.8 m;
//   pole-free — the same pole standing free on a platform, held by contact and friction.
// Actions are the desired accelerations [ẍ, ÿ] of FlightController interface (a), clipped to
// ±max_task_acceleration_mps2 (≈ 2.63 m/s², a 15° tilt). Altitude and heading are held.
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

#include "sim/disturbance.hpp"
#include "sim/env.hpp"
#include "sim/flight_controller.hpp"
#include "sim/ode_quad.hpp"
#include "sim/quad_params.hpp"
#include "sim/quad_physics.hpp"

namespace quadcrl::sim {

enum class TaskKind { kHover, kPole, kPoleFree };
enum class PhysicsBackend { kOde, kCvode };

// Parses "hover" | "pole" | "pole-free" and "ode" | "cvode"; throws std::invalid_argument
// listing the valid names otherwise.
TaskKind parse_task_kind(const std::string& name);
PhysicsBackend parse_physics_backend(const std::string& name);
std::string task_name(TaskKind kind);

// Standard deviations of the Gaussian noise added to the initial state at reset().
struct InitialNoise {
  double position_m = 0.02;
  double velocity_mps = 0.02;
  double attitude_rad = 0.01;   // roll and pitch
  double body_rate_radps = 0.01;
  double pole_tilt_rad = 0.05;  // about each body axis; smaller tilts stand on the free pole's base
};

struct TaskConfig {
  TaskKind kind = TaskKind::kHover;
  PhysicsBackend physics = PhysicsBackend::kOde;  // CVODE: hover only
  double physics_rate_hz = 500.0;
  double control_rate_hz = 20.0;  // must divide physics_rate_hz
  double episode_s = 40.0;

  double target_x_m = 0.0;  // hover target (altitude: controller.target_altitude_m)
  double target_y_m = 0.0;
  double start_x_m = 0.0;  // initial position, before noise
  double start_y_m = 0.0;
  double area_half_width_m = 2.5;  // the 5 × 5 m square around the target
  double crash_altitude_m = 0.1;   // below this the quadcopter has hit the ground
  double max_tilt_rad = std::numbers::pi / 2;  // beyond this it has tipped over
  double pole_min_top_height_m = 0.8;  // pole tasks: top relative to the body

  InitialNoise initial_noise;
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
  const QuadState& quad_state() const { return physics_->state(); }
  std::optional<PoleState> pole_state() const;
  // Episodes whose physics produced a non-finite state since construction (each ended as
  // terminated); a well-posed configuration keeps this at zero.
  std::int64_t diverged_episodes() const { return diverged_episodes_; }

 private:
  void write_observation(std::span<double> observation) const;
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
  std::int64_t elapsed_steps_ = 0;
  bool episode_diverged_ = false;
  std::int64_t diverged_episodes_ = 0;
};

}  // namespace quadcrl::sim
