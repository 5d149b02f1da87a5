// The environment options `fly`, `train` and `eval` share on the command line.
#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "sim/env_factory.hpp"

namespace quadcrl::daemon {

struct EnvCliOptions {
  std::string task = "hover";
  double seconds = 40.0;
  std::vector<double> wind_n;  // FX,FY,FZ
  double gusts_n = 0.0;
  double actuator_noise = 0.0;
  std::vector<double> start_m;  // X,Y
  std::string physics = "ode";

  // Throws std::invalid_argument for an unknown physics backend.
  sim::EnvOptions to_env_options() const;
};

// Adds --task, --seconds, --wind, --gusts, --actuator-noise, --start, --physics.
void add_env_options(CLI::App& command, EnvCliOptions& options, const std::string& tasks);

}  // namespace quadcrl::daemon
