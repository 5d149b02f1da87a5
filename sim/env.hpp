// The interface every environment implements and every learner and evaluator talks to.
//
// Observations and actions are flat arrays of doubles written into caller-owned buffers,
// so stepping allocates nothing. One instance per episode stream; not thread-safe.
#pragma once

#include <cstdint>
#include <span>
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

// Checks buffer sizes and that every action is finite; names the offending index.
void check_step_arguments(const EnvSpec& spec, std::span<const double> action, std::span<const double> observation);

}  // namespace quadcrl::sim
