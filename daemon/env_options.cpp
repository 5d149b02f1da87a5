#include "daemon/env_options.hpp"

namespace quadcrl::daemon {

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
  o.physics = sim::parse_physics_backend(physics);
  return o;
}

void add_env_options(CLI::App& c, EnvCliOptions& o, const std::string& tasks) {
  c.add_option("--task", o.task, tasks)->capture_default_str();
  c.add_option("--seconds", o.seconds, "Episode duration of the quadcopter tasks (s)")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 86400.0));
  c.add_option("--wind", o.wind_n, "Constant wind force FX,FY,FZ (N, NED world axes)")->delimiter(',')->expected(3);
  c.add_option("--gusts", o.gusts_n, "Gust force σ per horizontal axis (N, Ornstein-Uhlenbeck, τ = 1 s)")
      ->check(CLI::Range(0.0, 100.0));
  c.add_option("--actuator-noise", o.actuator_noise, "Relative σ of the motor commands")->check(CLI::Range(0.0, 0.99));
  c.add_option("--start", o.start_m, "Start position X,Y (m) relative to the target")->delimiter(',')->expected(2);
  c.add_option("--physics", o.physics, "ode | cvode (the reference model; hover only)")->capture_default_str();
}

}  // namespace quadcrl::daemon
