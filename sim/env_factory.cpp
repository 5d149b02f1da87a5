#include "sim/env_factory.hpp"

#include <stdexcept>

#include "sim/cartpole/cartpole.hpp"
#include "sim/mujoco/mujoco_task.hpp"
#include "sim/plugins/env_plugin.hpp"
#include "sim/quadcopter/ode_quad.hpp"

namespace quadcrl::sim {

bool is_task(const std::string& task) {
  if (is_plugin_task(task)) return task.size() > std::string(kPluginTaskPrefix).size();
  if (is_mujoco_task(task)) try {
      parse_mujoco_task(task);
      return true;
    } catch (const std::invalid_argument&) {
      return false;
    }
  return is_quad_task(task) || task == "cartpole";
}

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
  if (is_plugin_task(task)) return make_plugin_env(task.substr(std::string(kPluginTaskPrefix).size()));
  if (is_mujoco_task(task)) {
    MujocoConfig c;
    c.task = parse_mujoco_task(task);
    c.model = options.model_path;
    c.max_episode_steps = options.episode_steps;
    return make_mujoco_env(c);
  }
  throw std::invalid_argument(
      "unknown task '" + task +
      "' (expected hover, pole, pole-free, cartpole, mujoco:inverted-pendulum, mujoco:reacher, mujoco:humanoid or plugin:PATH)");
}

void begin_simulation_thread() { allocate_ode_thread_data(); }

void end_simulation_thread() { free_ode_thread_data(); }

}  // namespace quadcrl::sim
