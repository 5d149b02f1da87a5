#include "sim/env_factory.hpp"

#include <stdexcept>

#include "sim/cartpole.hpp"

namespace quadcrl::sim {

bool is_task(const std::string& task) { return is_quad_task(task) || task == "cartpole"; }

bool is_quad_task(const std::string& task) { return task == "hover" || task == "pole" || task == "pole-free"; }

TaskConfig quad_task_config(const std::string& task, const EnvOptions& o) {
  TaskConfig c;
  c.kind = parse_task_kind(task);
  c.physics = o.physics;
  c.episode_s = o.episode_s;
  c.start_x_m = o.start_x_m;
  c.start_y_m = o.start_y_m;
  c.controller.target_altitude_m = o.altitude_m;
  c.disturbance.wind_force_n = o.wind_force_n;
  c.disturbance.gust_sigma_n = o.gust_sigma_n;
  c.disturbance.actuator_noise = o.actuator_noise;
  c.sensing = o.sensing;
  c.validate();
  return c;
}

std::unique_ptr<Env> make_env(const std::string& task, const EnvOptions& options) {
  if (task == "cartpole") return std::make_unique<CartPole>();
  if (is_quad_task(task)) return std::make_unique<QuadTask>(quad_task_config(task, options));
  throw std::invalid_argument("unknown task '" + task + "' (expected hover, pole, pole-free or cartpole)");
}

}  // namespace quadcrl::sim
