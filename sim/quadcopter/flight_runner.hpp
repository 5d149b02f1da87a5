// Flies a controller through one episode of a quadcopter task for its whole duration — on
// past the first terminal state, as the thesis's evaluation does — recording the trajectory
// and the flight metrics.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/controller.hpp"
#include "sim/quadcopter/flight_metrics.hpp"
#include "sim/quadcopter/quad_task.hpp"
#include "sim/quadcopter/waypoints.hpp"

namespace quadcrl::sim {

struct Flight {
  std::vector<std::string> action_names;  // of TrajectorySample::action, as many as the task has
  std::vector<TrajectorySample> samples;
  FlightMetrics metrics;
};

// With `waypoints` the target follows them (positions stay relative to the current target).
Flight fly(QuadTask& task, Controller& controller, std::uint64_t seed, WaypointFollower* waypoints = nullptr);

}  // namespace quadcrl::sim
