#include "sim/quadcopter/waypoints.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include "sim/csv.hpp"

namespace quadcrl::sim {

namespace {

constexpr const char* kHeader = "x_m,y_m,altitude_m,hold_s";
constexpr std::size_t kMaxWaypoints = 10000;

Waypoint parse_waypoint(const std::string& line) {
  const std::vector<std::string> f = split_fields(line);
  if (f.size() != 4) throw std::invalid_argument("expected 4 fields (" + std::string(kHeader) + ")");
  const Waypoint w{parse_finite(f[0], "x_m"), parse_finite(f[1], "y_m"), parse_finite(f[2], "altitude_m"),
                   parse_finite(f[3], "hold_s")};
  if (w.altitude_m <= 0) throw std::invalid_argument("altitude must be above the ground");
  if (w.hold_s < 0) throw std::invalid_argument("hold time must be >= 0");
  return w;
}

}  // namespace

std::vector<Waypoint> load_waypoints(const std::filesystem::path& path) {
  std::vector<Waypoint> waypoints;
  read_csv_rows(path, kHeader, "a waypoint file", [&](const std::string& line) {
    if (waypoints.size() == kMaxWaypoints) throw std::invalid_argument("more than 10000 waypoints");
    waypoints.push_back(parse_waypoint(line));
  });
  if (waypoints.empty()) throw std::runtime_error(path.string() + " holds no waypoint");
  return waypoints;
}

WaypointFollower::WaypointFollower(std::vector<Waypoint> waypoints, double reach_radius_m)
    : waypoints_(std::move(waypoints)), reach_radius_m_(reach_radius_m) {
  if (waypoints_.empty()) throw std::invalid_argument("WaypointFollower: no waypoint");
  if (!(reach_radius_m > 0)) throw std::invalid_argument("WaypointFollower: the reach radius must be > 0");
}

void WaypointFollower::start(QuadTask& task) {
  current_ = reached_ = 0;
  held_s_ = 0;
  aim(task);
}

void WaypointFollower::aim(QuadTask& task) const {
  const Waypoint& w = waypoints_[current_];
  task.set_target(w.x_m, w.y_m, w.altitude_m);
}

void WaypointFollower::update(QuadTask& task, double dt_s) {
  if (reached_ == size()) return;
  const QuadState& s = task.quad_state();
  const Waypoint& w = waypoints_[current_];
  const double distance = std::hypot(s.position_m.x() - w.x_m, s.position_m.y() - w.y_m, -s.position_m.z() - w.altitude_m);
  held_s_ = distance <= reach_radius_m_ ? held_s_ + dt_s : 0.0;
  if (held_s_ < w.hold_s || distance > reach_radius_m_) return;
  ++reached_;
  held_s_ = 0;
  if (current_ + 1 < size()) {
    ++current_;
    aim(task);
  }
}

}  // namespace quadcrl::sim
