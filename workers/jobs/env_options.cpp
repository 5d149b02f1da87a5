#include "workers/jobs/env_options.hpp"

#include "workers/jobs/command_options.hpp"
#include "workers/jobs/spec_fields.hpp"

namespace quadcrl::workers {

sim::EnvOptions EnvCliOptions::to_env_options() const {
  sim::EnvOptions o;
  o.episode_s = seconds;
  if (!wind_n.empty()) o.wind_force_n = {wind_n[0], wind_n[1], wind_n[2]};
  o.gust_sigma_n = gusts_n;
  o.actuator_noise = actuator_noise;
  if (!start_m.empty()) {
    o.start_x_m = start_m[0];
    o.start_y_m = start_m[1];
  }
  o.altitude_m = altitude_m;
  o.sensing.position_sigma_m = estimate_error_m;
  o.sensing.position_smoothing_s = estimate_smoothing_s;
  o.sensing.velocity_sigma_mps = velocity_noise_mps;
  o.sensing.latency_s = latency_s;
  o.physics = sim::parse_physics_backend(physics);
  o.model_path = model;
  o.episode_steps = episode_steps;
  return o;
}

void add_env_options(CLI::App& command, EnvCliOptions& options, const std::vector<std::string>& tasks) {
  CliFields fields(command);
  visit_env_fields(options, fields, tasks);
}

}  // namespace quadcrl::workers
