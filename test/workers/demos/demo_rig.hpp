// What the demonstration tests share: the AR.Drone hover task of chapter 3 and scripted
// pilots that record demonstrations on it.
#pragma once

#include <cstdint>
#include <vector>

#include "sim/pilots/scripted_pilot.hpp"
#include "workers/demos/demo_recorder.hpp"

namespace quadcrl::workers::testing {

using policy::soiam::Planes;

inline sim::TaskConfig drone_hover(double seconds) {
  sim::TaskConfig c;
  c.command = sim::CommandInterface::kDrone;
  c.episode_s = seconds;
  c.disturbance.gust_sigma_n = 0.05;
  c.disturbance.actuator_noise = 0.02;
  return c;
}

// Scripted pilots for the recorder, one per plane.
struct Pilots {
  sim::ScriptedPilot xy{0.05, sim::PilotPlane::kXy}, z{0.05, sim::PilotPlane::kZ}, both{0.05, sim::PilotPlane::kBoth};
  PilotFor pilot_for() {
    return [this](Planes p) -> sim::Controller& { return p == Planes::kXy ? xy : p == Planes::kZ ? z : both; };
  }
};

inline std::vector<DemoEpisode> record(double seconds, std::uint64_t seed = 1) {
  Pilots pilots;
  RecordOptions o;
  o.seconds = seconds;
  o.seed = seed;
  return record_demonstration(drone_hover(o.episode_s), pilots.pilot_for(), o);
}

}  // namespace quadcrl::workers::testing
