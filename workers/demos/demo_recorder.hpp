// Records demonstrations (thesis §3.4.1): a pilot flies the hover task through the AR.Drone
// command interface from random initial positions to the target, episode after episode,
// and every control step's position error and command is kept. The XY and Z planes are
// flown in separate episodes (step 3 of §3.4.1) unless one plane or both at once is asked
// for. A random start is a target moved away from the quadcopter after the reset: uniform
// in a disc for XY, uniform in ±start_altitude_m for Z.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/controller.hpp"
#include "sim/quadcopter/quad_task.hpp"
#include "workers/demos/demonstration.hpp"

namespace quadcrl::workers {

enum class DemoPlanes { kSeparate, kXy, kZ, kBoth };
DemoPlanes parse_demo_planes(const std::string& name);  // "separate" | "xy" | "z" | "both"

struct RecordOptions {
  double seconds = 600.0;                     // in total
  double episode_s = 10.0;                    // per episode
  DemoPlanes planes = DemoPlanes::kSeparate;  // separate: two XY episodes, then one Z, …
  double start_radius_m = 1.5;
  double start_altitude_m = 1.0;
  std::uint64_t seed = 1;  // episode k resets with seed + k
  bool real_time = false;  // pace the flight to the wall clock (a human pilot)
  void validate() const;   // throws std::invalid_argument
};

// The pilot for an episode of the given plane (it is reset with the episode's seed).
using PilotFor = std::function<sim::Controller&(policy::soiam::Planes)>;
// Called after each episode with it and the seconds flown so far (to save it at once).
using EpisodeDone = std::function<void(const DemoEpisode&, double)>;

// `config` must use CommandInterface::kDrone on the hover task. The last episode is
// shorter when `seconds` is not a whole number of episodes.
std::vector<DemoEpisode> record_demonstration(const sim::TaskConfig& config, const PilotFor& pilot, const RecordOptions& options,
                                              const EpisodeDone& done = {});

}  // namespace quadcrl::workers
