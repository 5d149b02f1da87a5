// The environment options `fly`, `train`, `eval` and job specs share, listed once (see
// daemon/spec_fields.hpp for what the list becomes).
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "sim/env_factory.hpp"

namespace quadcrl::daemon {

inline const std::vector<std::string> kAllTasks = {"hover", "pole", "pole-free", "cartpole"};
inline const std::vector<std::string> kQuadTasks = {"hover", "pole", "pole-free"};

struct EnvCliOptions {
  std::string task = "hover";
  double seconds = 40.0;
  std::vector<double> wind_n;  // FX,FY,FZ
  double gusts_n = 0.0;
  double actuator_noise = 0.0;
  std::vector<double> start_m;  // X,Y
  std::string physics = "ode";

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
  v.choice("physics", o.physics, {"ode", "cvode"}, "Physics (cvode: the reference model; hover only)");
}

// Adds --task (one of `tasks`), --seconds, --wind, --gusts, --actuator-noise, --start, --physics.
void add_env_options(CLI::App& command, EnvCliOptions& options, const std::vector<std::string>& tasks);

}  // namespace quadcrl::daemon
