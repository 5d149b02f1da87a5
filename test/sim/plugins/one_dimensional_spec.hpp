// The spec of the test plugins' smallest environment: one observation, one action in
// [-1, 1], 1-s steps, 10-step episodes.
#pragma once

#include <string>

#include "sim/env.hpp"

namespace quadcrl::testing {

inline sim::EnvSpec one_dimensional_spec(std::string name) {
  return {.name = std::move(name),
          .observation_size = 1,
          .action_size = 1,
          .action_low = {-1.0},
          .action_high = {1.0},
          .control_period_s = 1.0,
          .max_episode_steps = 10};
}

}  // namespace quadcrl::testing
