// The environment options `fly`, `train`, `eval` and job specs share, listed once (see
// workers/jobs/spec_fields.hpp for what the list becomes).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/env_factory.hpp"

namespace quadcrl::workers {

// "plugin:PATH": an environment plugin (sim/plugins/env_plugin.hpp) at an absolute path.
inline const std::vector<std::string> kAllTasks = {
    "hover", "pole", "pole-free", "cartpole", "mujoco:inverted-pendulum", "mujoco:reacher", "mujoco:humanoid", "plugin:PATH"};
inline const std::vector<std::string> kQuadTasks = {"hover", "pole", "pole-free"};

struct EnvCliOptions {
  std::string task = "hover";
  double seconds = sim::EnvOptions{}.episode_s;
  std::vector<double> wind_n;  // FX,FY,FZ
  double gusts_n = sim::EnvOptions{}.gust_sigma_n;
  double actuator_noise = sim::EnvOptions{}.actuator_noise;
  std::vector<double> start_m;  // X,Y
  double altitude_m = sim::EnvOptions{}.altitude_m;
  double estimate_error_m = sim::SensingConfig{}.position_sigma_m;
  double estimate_smoothing_s = sim::SensingConfig{}.position_smoothing_s;
  double velocity_noise_mps = sim::SensingConfig{}.velocity_sigma_mps;
  double latency_s = sim::SensingConfig{}.latency_s;
  std::string physics = "ode";
  std::string model;  // MuJoCo tasks
  std::int64_t episode_steps = sim::EnvOptions{}.episode_steps;
  sim::EnvOptions to_env_options() const;
};

template <class Options, class Visitor>
void visit_env_fields(Options& o, Visitor& v, const std::vector<std::string>& tasks) {
  v.choice("task", o.task, tasks, "Task");
  v.number("seconds", o.seconds, 0.05, 86400.0, "Episode duration of the quadcopter tasks (s)");
  v.numbers("wind", o.wind_n, 3, -100.0, 100.0, "Constant wind force FX,FY,FZ (N, NED world axes)");
  v.number("gusts", o.gusts_n, 0.0, 100.0, "Gust force σ per horizontal axis (N, Ornstein-Uhlenbeck, τ = 1 s)");
  v.number("actuator_noise", o.actuator_noise, 0.0, 0.99, "Relative σ of the motor commands");
  v.numbers("start", o.start_m, 2, -100.0, 100.0, "Start position X,Y (m) relative to the target");
  v.number("altitude", o.altitude_m, 0.2, 100.0, "Target altitude above the ground (m); the quadcopter starts there");
  v.number("estimate_error", o.estimate_error_m, 0.0, 10.0,
           "σ of the position estimate's slowly wandering error (m; OU, τ = 1 s)");
  v.number("estimate_smoothing", o.estimate_smoothing_s, 0.0, 10.0,
           "Low-pass time constant of that error (s; an EKF's smoothing)");
  v.number("velocity_noise", o.velocity_noise_mps, 0.0, 10.0, "σ of white noise on the velocity estimate (m/s)");
  v.number("latency", o.latency_s, 0.0, 2.0, "Age of the state estimate when the command goes out (s)");
  v.choice("physics", o.physics, {"ode", "cvode"}, "Physics (cvode: the reference model; hover only)");
  v.path("model", o.model, "MuJoCo tasks: this model file instead of the task's own (its joints and actuators must fit)");
  v.integer("episode_steps", o.episode_steps, std::int64_t{0}, std::int64_t{10'000'000},
            "MuJoCo tasks: steps per episode (0: the task's default: 1000 pendulum and humanoid, 50 reacher)");
}

}  // namespace quadcrl::workers
