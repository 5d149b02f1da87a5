// Waypoint files (errors that name the line) and a target that advances once a waypoint is
// reached and held.
#include "sim/quadcopter/waypoints.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "sim/quadcopter/baseline_controllers.hpp"
#include "sim/quadcopter/flight_runner.hpp"

namespace quadcrl::sim {
namespace {

std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path;
}

TEST(Waypoints, FileErrorsNameTheLine) {
  const auto good = write_file("wp_good.csv", "x_m,y_m,altitude_m,hold_s\n0,0,1.02,1\n0.8,0,1.02,0\n");
  EXPECT_EQ(load_waypoints(good).size(), 2u);
  // Written on Windows: the same waypoints, and an error without a carriage return in it.
  const auto crlf = write_file("wp_crlf.csv", "x_m,y_m,altitude_m,hold_s\r\n0,0,1.02,1\r\n0.8,0,1.02,0\r\n");
  EXPECT_EQ(load_waypoints(crlf).size(), 2u);
  try {
    load_waypoints(write_file("wp_crlf_bad.csv", "x_m,y_m,altitude_m,hold_s\r\n0,0,1.02,x\r\n"));
    ADD_FAILURE() << "a bad row was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).find('\r'), std::string::npos) << e.what();
  }
  const auto expect_error = [](const std::filesystem::path& p, const std::string& part) {
    try {
      load_waypoints(p);
      ADD_FAILURE() << "accepted " << p;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect_error(write_file("wp_header.csv", "x,y\n0,0\n"), "first line");
  expect_error(write_file("wp_nan.csv", "x_m,y_m,altitude_m,hold_s\n0,0,1,0\nnan,0,1,0\n"), ":3:");
  expect_error(write_file("wp_ground.csv", "x_m,y_m,altitude_m,hold_s\n0,0,0,0\n"), "above the ground");
  expect_error(write_file("wp_fields.csv", "x_m,y_m,altitude_m,hold_s\n0,0,1\n"), "4 fields");
  expect_error(write_file("wp_empty.csv", "x_m,y_m,altitude_m,hold_s\n"), "no waypoint");
  expect_error(std::filesystem::temp_directory_path() / "wp_missing.csv", "cannot read");
}

TEST(Waypoints, TargetAdvancesOnceAWaypointIsReachedAndHeld) {
  TaskConfig c;  // the PID flies interface (a), which holds the waypoint's altitude
  c.episode_s = 30;
  QuadTask task(c);
  const double h = c.controller.target_altitude_m;
  WaypointFollower follower({{0.0, 0.0, h, 1.0}, {1.0, 0.0, h, 1.0}, {1.0, 1.0, h + 0.5, 0.0}}, 0.1);
  PositionPid pid(task.spec().control_period_s);
  const Flight f = fly(task, pid, 1, &follower);
  EXPECT_EQ(follower.reached(), 3);
  const TrajectorySample& end = f.samples.back();
  EXPECT_DOUBLE_EQ(end.target_x_m, 1.0);
  EXPECT_DOUBLE_EQ(end.target_altitude_m, h + 0.5);
  EXPECT_NEAR(end.altitude_m, h + 0.5, 0.1);
  EXPECT_LT(std::hypot(end.x_m, end.y_m), 0.1);
}

}  // namespace
}  // namespace quadcrl::sim
