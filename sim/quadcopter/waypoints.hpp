// A waypoint sequence for `quadcrl fly --waypoints FILE` (thesis §3.5.2): the task's target
// moves to each waypoint in turn; the next one becomes the target once the quadcopter has
// stayed within `reach_radius_m` of the current one for its hold time. After the last it
// hovers there.
//
// File: CSV with the header "x_m,y_m,altitude_m,hold_s", one waypoint per line, positions in
// the world frame (x north, y east, altitude above the ground).
#pragma once

#include <filesystem>
#include <vector>

#include "sim/quadcopter/quad_task.hpp"

namespace quadcrl::sim {

struct Waypoint {
  double x_m = 0, y_m = 0, altitude_m = 1;
  double hold_s = 0;
};

// Throws std::runtime_error naming the file and line (missing file, bad header, a field
// that is not a finite number, altitude ≤ 0, hold < 0, no waypoint, more than 10,000).
std::vector<Waypoint> load_waypoints(const std::filesystem::path& csv);

class WaypointFollower {
 public:
  explicit WaypointFollower(std::vector<Waypoint> waypoints, double reach_radius_m = 0.1);

  // Sets the first waypoint as the task's target (after task.reset()).
  void start(QuadTask& task);
  // After each step: advances the target when the current waypoint is reached and held.
  void update(QuadTask& task, double dt_s);

  int current() const { return current_; }
  int reached() const { return reached_; }  // waypoints reached so far
  int size() const { return static_cast<int>(waypoints_.size()); }

 private:
  void aim(QuadTask& task) const;

  std::vector<Waypoint> waypoints_;
  double reach_radius_m_;
  int current_ = 0;
  int reached_ = 0;
  double held_s_ = 0;
};

}  // namespace quadcrl::sim
