// The interface every environment implements and every learner and evaluator talks to.
//
// Observations and actions are flat arrays of doubles written into caller-owned buffers,
// so stepping allocates nothing. One instance per episode stream; not thread-safe.
//
// Action scaling: an environment sees actions in its own units, within [action_low,
// action_high]. The learned policy acts in [−1, 1] per dimension; rollouts and evaluations
// clip its output to [−1, 1] and map it linearly, a = low + (u + 1)/2 · (high − low)
// (workers::to_env_action, workers/training/rollout.hpp), so u = −1, 0, 1 become low, the middle and
// high. Choose the bounds so that the middle is a sensible neutral action. Other callers
// (pilots, tests) pass actions directly and may exceed the bounds: step() clips them.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace quadcrl::sim {

struct EnvSpec {
  std::string name;
  int observation_size = 0;
  int action_size = 0;
  // Actions outside [action_low, action_high] are clipped to it by step().
  std::vector<double> action_low;
  std::vector<double> action_high;
  double control_period_s = 0.0;  // simulated time per step()
  std::int64_t max_episode_steps = 0;
};

struct StepInfo {
  std::int64_t elapsed_steps = 0;  // steps since reset, this one included
  double time_s = 0.0;             // simulated time since reset
  bool left_area = false;          // outside the task's square
  bool crashed = false;            // hit the ground or tipped over
  bool diverged = false;           // the physics state became non-finite
  bool pole_fell = false;          // pole tasks: the pole's top dropped too low or fell off
};

struct StepResult {
  double reward = 0.0;
  bool terminated = false;  // reached a terminal state: do not bootstrap the value
  bool truncated = false;   // hit the time limit: bootstrap from V(s_T)
  StepInfo info;
};

class Env {
 public:
  virtual ~Env() = default;
  virtual const EnvSpec& spec() const = 0;

  // Starts an episode; the same seed and configuration give a bit-identical episode.
  // Writes spec().observation_size values into `observation`.
  virtual void reset(std::uint64_t seed, std::span<double> observation) = 0;

  // Applies `action` (spec().action_size values) for one control period. Throws
  // std::invalid_argument if an action is NaN or infinite, or a buffer has the wrong size:
  // that is the caller's bug. Stepping past a terminal state keeps the physics running
  // (evaluators fly the whole duration); learners reset instead.
  virtual StepResult step(std::span<const double> action, std::span<double> observation) = 0;
};

// Checks buffer sizes and that every action is finite; names the offending index. Inline,
// so that an environment plugin can call it without quadcrl exporting anything to it.
inline void check_step_arguments(const EnvSpec& spec, std::span<const double> action, std::span<const double> observation) {
  if (static_cast<int>(action.size()) != spec.action_size)
    throw std::invalid_argument(spec.name + ": action has " + std::to_string(action.size()) + " values, expected " +
                                std::to_string(spec.action_size));
  if (static_cast<int>(observation.size()) != spec.observation_size)
    throw std::invalid_argument(spec.name + ": observation buffer has " + std::to_string(observation.size()) +
                                " values, expected " + std::to_string(spec.observation_size));
  for (std::size_t i = 0; i < action.size(); ++i)
    if (!std::isfinite(action[i]))
      throw std::invalid_argument(spec.name + ": action[" + std::to_string(i) + "] is " +
                                  (std::isnan(action[i]) ? "NaN" : "infinite") + "; actions must be finite");
}

}  // namespace quadcrl::sim
