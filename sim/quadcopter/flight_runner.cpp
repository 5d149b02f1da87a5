#include "sim/quadcopter/flight_runner.hpp"

#include <algorithm>
#include <optional>

namespace quadcrl::sim {

namespace {

TrajectorySample sample_of(const QuadTask& task, double time_s, std::span<const double> action, double reward) {
  const QuadState& s = task.quad_state();
  const EulerAngles e = euler_from_rotation(s.attitude.toRotationMatrix());
  TrajectorySample out;
  out.time_s = time_s;
  out.x_m = s.position_m.x() - task.target().x_m;
  out.y_m = s.position_m.y() - task.target().y_m;
  out.target_x_m = task.target().x_m;
  out.target_y_m = task.target().y_m;
  out.target_altitude_m = task.target().altitude_m;
  out.altitude_m = -s.position_m.z();
  out.roll_rad = e.roll_rad;
  out.pitch_rad = e.pitch_rad;
  out.yaw_rad = e.yaw_rad;
  std::copy(action.begin(), action.end(), out.action.begin());
  out.reward = reward;
  if (const std::optional<PoleState> pole = task.pole_state())
    out.pole_top = {pole->top_m.x() - task.target().x_m, pole->top_m.y() - task.target().y_m, -pole->top_m.z()};
  return out;
}

std::vector<std::string> action_names(const TaskConfig& c) {
  if (c.command == CommandInterface::kDrone) return {"roll_cmd", "pitch_cmd", "yaw_rate_cmd", "vertical_speed_cmd"};
  return {"ax_cmd_mps2", "ay_cmd_mps2"};
}

}  // namespace

Flight fly(QuadTask& task, Controller& controller, std::uint64_t seed, WaypointFollower* waypoints) {
  const EnvSpec& spec = task.spec();
  std::vector<double> observation(spec.observation_size), action(spec.action_size, 0.0);
  task.reset(seed, observation);
  if (waypoints) {
    waypoints->start(task);
    task.observe(observation);
  }
  controller.reset(seed);

  Flight flight;
  flight.action_names = action_names(task.config());
  flight.samples.reserve(static_cast<std::size_t>(spec.max_episode_steps) + 1);
  flight.samples.push_back(sample_of(task, 0.0, action, 0.0));
  std::optional<double> terminal_at_s;
  for (std::int64_t k = 0; k < spec.max_episode_steps; ++k) {
    controller.act(observation, action);
    const StepResult r = task.step(action, observation);
    if (!terminal_at_s) flight.metrics.episode_return += r.reward;
    if (r.terminated && !terminal_at_s) terminal_at_s = r.info.time_s;
    if (r.info.left_area && !flight.metrics.left_area_at_s) flight.metrics.left_area_at_s = r.info.time_s;
    flight.samples.push_back(sample_of(task, r.info.time_s, action, r.reward));
    if (r.info.diverged) break;  // nothing left to fly
    if (waypoints) {
      waypoints->update(task, spec.control_period_s);
      task.observe(observation);
    }
  }
  flight.metrics.survived_s = terminal_at_s.value_or(flight.samples.back().time_s);
  add_position_metrics(flight.samples, flight.metrics);
  return flight;
}

}  // namespace quadcrl::sim
