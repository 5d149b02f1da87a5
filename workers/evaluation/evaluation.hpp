// Evaluating a checkpoint: fly its policy (mean action) through several episodes.
#pragma once

#include <cstdint>
#include <vector>

#include "policy/checkpoint.hpp"
#include "sim/env_factory.hpp"
#include "sim/quadcopter/flight_runner.hpp"

namespace quadcrl::workers {

struct EpisodeOutcome {
  double episode_return = 0.0;
  std::int64_t steps = 0;
  bool terminated = false;
};

// Quadcopter tasks: one Flight per episode (the whole duration, metrics of thesis §3.5).
std::vector<sim::Flight> evaluate_flights(const policy::Checkpoint& checkpoint, const std::string& task,
                                          const sim::EnvOptions& options, int episodes, std::uint64_t seed);

// Any task: return and length per episode, stopping at the episode's end.
std::vector<EpisodeOutcome> evaluate_episodes(const policy::Checkpoint& checkpoint, const std::string& task,
                                              const sim::EnvOptions& options, int episodes, std::uint64_t seed);

}  // namespace quadcrl::workers
