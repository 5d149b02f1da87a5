// Something that flies a task: maps each observation to an action. The baselines live in
// sim/quadcopter/baseline_controllers.hpp; learned policies implement the same interface.
#pragma once

#include <cstdint>
#include <span>

namespace quadcrl::sim {

class Controller {
 public:
  virtual ~Controller() = default;
  // Clears internal state (integrators, estimator drift) at the start of an episode.
  virtual void reset(std::uint64_t seed) = 0;
  // Writes one action for `observation`, called once per control period.
  virtual void act(std::span<const double> observation, std::span<double> action) = 0;
};

}  // namespace quadcrl::sim
