#include "sim/flight_runner.hpp"

#include <optional>

namespace quadcrl::sim {

namespace {

TrajectorySample sample_of(const QuadTask& task, double time_s, std::span<const double> action, double reward) {
  const QuadState& s = task.quad_state();
  const EulerAngles e = euler_from_rotation(s.attitude.toRotationMatrix());
  TrajectorySample out;
  out.time_s = time_s;
  out.x_m = s.position_m.x() - task.config().target_x_m;
  out.y_m = s.position_m.y() - task.config().target_y_m;
  out.altitude_m = -s.position_m.z();
  out.roll_rad = e.roll_rad;
  out.pitch_rad = e.pitch_rad;
  out.yaw_rad = e.yaw_rad;
  out.ax_cmd_mps2 = action[0];
  out.ay_cmd_mps2 = action[1];
  out.reward = reward;
  return out;
}

}  // namespace

Flight fly(QuadTask& task, Controller& controller, std::uint64_t seed) {
  const EnvSpec& spec = task.spec();
  std::vector<double> observation(spec.observation_size), action(spec.action_size, 0.0);
  task.reset(seed, observation);
  controller.reset(seed);

  Flight flight;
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
  }
  flight.metrics.survived_s = terminal_at_s.value_or(flight.samples.back().time_s);
  add_position_metrics(flight.samples, flight.metrics);
  return flight;
}

}  // namespace quadcrl::sim
