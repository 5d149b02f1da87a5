#include "sim/env.hpp"

#include <cmath>
#include <stdexcept>

namespace quadcrl::sim {

void check_step_arguments(const EnvSpec& spec, std::span<const double> action, std::span<const double> observation) {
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
