// Builds any task by name with the options the command line and job specs share.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include <Eigen/Core>

#include "sim/env.hpp"
#include "sim/quadcopter/quad_task.hpp"

namespace quadcrl::sim {

struct EnvOptions {
  Eigen::Vector3d wind_force_n = Eigen::Vector3d::Zero();
  double gust_sigma_n = 0.0;
  double actuator_noise = 0.0;
  SensingConfig sensing;                      // quadcopter tasks: the state estimate the controller sees
  double episode_s = TaskConfig{}.episode_s;  // quadcopter tasks
  double start_x_m = 0.0, start_y_m = 0.0;
  double altitude_m = FlightControllerConfig{}.target_altitude_m;  // quadcopter tasks: above the ground
  PhysicsBackend physics = PhysicsBackend::kOde;
  std::string model_path;          // MuJoCo tasks: another model file (empty: the task's own)
  std::int64_t episode_steps = 0;  // MuJoCo tasks: the episode limit (0: the task's default)
};

// Task names: hover | pole | pole-free | cartpole | mujoco:inverted-pendulum | mujoco:reacher |
// mujoco:humanoid | plugin:/path/to/library.so (sim/plugins/env_plugin.hpp).
bool is_task(const std::string& task);
bool is_quad_task(const std::string& task);
TaskConfig quad_task_config(const std::string& task, const EnvOptions& options);
// Throws std::invalid_argument for an unknown task or a bad option.
std::unique_ptr<Env> make_env(const std::string& task, const EnvOptions& options);

// A thread that steps environments made on another thread calls the first before its
// first step and the second after its last (ODE's collision needs its per-thread data).
// Each environment must be stepped by one thread at a time.
void begin_simulation_thread();
void end_simulation_thread();

}  // namespace quadcrl::sim
