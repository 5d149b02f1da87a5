// Flies a controller through one episode of a quadcopter task for its whole duration — on
// past the first terminal state, as the thesis's evaluation does — recording the trajectory
// and the flight metrics.
#pragma once

#include <cstdint>
#include <vector>

#include "sim/controller.hpp"
#include "sim/flight_metrics.hpp"
#include "sim/quad_task.hpp"

namespace quadcrl::sim {

struct Flight {
  std::vector<TrajectorySample> samples;
  FlightMetrics metrics;
};

Flight fly(QuadTask& task, Controller& controller, std::uint64_t seed);

}  // namespace quadcrl::sim
