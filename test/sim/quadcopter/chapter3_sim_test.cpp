// What chapter 3's flights add to the simulator: the AR.Drone command interface on the
// hover task, a target that moves (waypoints), the state estimate the controller sees
// (sensing), and the scripted pilot of the demonstrations.
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "sim/quadcopter/baseline_controllers.hpp"
#include "sim/quadcopter/flight_runner.hpp"
#include "sim/quadcopter/quad_task.hpp"
#include "sim/pilots/scripted_pilot.hpp"
#include "sim/quadcopter/waypoints.hpp"
#include "test/allocation_counter.hpp"

namespace quadcrl::sim {
namespace {


TaskConfig drone_hover() {
  TaskConfig c;
  c.command = CommandInterface::kDrone;
  return c;
}

TEST(DroneInterface, HoverTaskTakesTheFourAxisCommandAndReportsAltitude) {
  QuadTask task(drone_hover());
  EXPECT_EQ(task.spec().action_size, 4);
  EXPECT_EQ(task.spec().observation_size, 11);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(task.spec().action_low[k], -1.0);
    EXPECT_EQ(task.spec().action_high[k], 1.0);
  }
  std::vector<double> obs(11);
  task.reset(1, obs);
  // Full climb for 2 s: 0.7 m/s at most, so between 0.8 and 1.4 m up, and the climb rate shows.
  const std::array<double, 4> climb{0, 0, 0, 1};
  for (int k = 0; k < 40; ++k) task.step(climb, obs);
  EXPECT_GT(obs[kDroneAltitude], 0.8);
  EXPECT_LT(obs[kDroneAltitude], 1.4);
  EXPECT_NEAR(obs[kDroneClimbRate], 0.7, 0.07);  // the vertical-speed loop is proportional: within 10%
  EXPECT_NEAR(obs[kDroneHeading], 0.0, 0.01);
  // Pitch forward (< 0) flies towards +x, roll right (> 0) towards +y.
  task.reset(1, obs);
  const std::array<double, 4> forward_right{0.5, -0.5, 0, 0};
  for (int k = 0; k < 20; ++k) task.step(forward_right, obs);
  EXPECT_GT(obs[0], 0.2);
  EXPECT_GT(obs[1], 0.2);
  const std::array<double, 4> nan{0, std::nan(""), 0, 0};
  EXPECT_THROW(task.step(nan, obs), std::invalid_argument);
}

TEST(MovingTarget, ObservationFollowsTheTargetAndResetRestoresIt) {
  QuadTask task(drone_hover());
  std::vector<double> obs(11);
  task.reset(1, obs);
  const double x0 = obs[0];
  task.set_target(1.0, -2.0, task.config().controller.target_altitude_m + 0.5);
  task.observe(obs);
  EXPECT_NEAR(obs[0], x0 - 1.0, 1e-12);
  EXPECT_NEAR(obs[kDroneAltitude], -0.5, 0.05);
  EXPECT_THROW(task.set_target(0, 0, -1), std::invalid_argument);
  EXPECT_THROW(task.set_target(std::nan(""), 0, 1), std::invalid_argument);
  task.reset(1, obs);
  EXPECT_DOUBLE_EQ(obs[0], x0);
}

TEST(Sensing, OffMeansTheTrueStateAndLatencyDelaysItByWholeSteps) {
  TaskConfig late = drone_hover();
  late.sensing.latency_s = 0.1;  // two control periods at 20 Hz
  QuadTask truth(drone_hover()), delayed(late);
  std::vector<double> a(11), b(11);
  truth.reset(3, a);
  delayed.reset(3, b);
  EXPECT_EQ(a, b);
  std::vector<std::vector<double>> seen{a};
  const std::array<double, 4> command{0.3, -0.2, 0, 0.5};
  for (int k = 1; k <= 10; ++k) {
    truth.step(command, a);
    delayed.step(command, b);
    seen.push_back(a);
    const std::vector<double>& expected = seen[k >= 2 ? k - 2 : 0];
    for (int i = 0; i < 11; ++i) EXPECT_NEAR(b[i], expected[i], 1e-12) << "step " << k << " value " << i;
  }
}

TEST(Sensing, PositionErrorHasTheConfiguredSpreadAndMovesSmoothly) {
  TaskConfig c = drone_hover();
  c.episode_s = 1000;
  c.sensing.position_sigma_m = 0.04;
  c.sensing.position_smoothing_s = 0.5;
  QuadTask truth(drone_hover()), sensed(c);
  std::vector<double> a(11), b(11);
  double sum2 = 0, step2 = 0, previous = 0;
  const int steps = 20000;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    truth.reset(seed, a);
    sensed.reset(seed, b);
    previous = b[0] - a[0];
    for (int k = 0; k < steps / 4; ++k) {
      const std::array<double, 4> hold{0, 0, 0, 0};
      truth.step(hold, a);
      sensed.step(hold, b);
      const double error = b[0] - a[0];
      sum2 += error * error;
      step2 += (error - previous) * (error - previous);
      previous = error;
    }
  }
  // Per control period Δ = 0.05 s the OU error w moves as w' = a·w + σ·√(1 − a²)·n with
  // a = e^(−Δ/τ), τ = 1 s, and the estimate follows it as p' = p + s·(w' − p) with
  // s = 1 − b, b = e^(−Δ/T), T = 0.5 s. Summing the geometric series of that filter over the
  // OU's autocovariance σ²·a^|i−j| gives the stationary spread and step size:
  //   Var p = σ²·(1 − b)(1 + ab) / ((1 + b)(1 − ab)),
  //   E (p' − p)² = s²·σ²·(1 + Var p / σ² − 2·s·a / (1 − ab)).
  const double a_ou = std::exp(-0.05 / 1.0), b_lp = std::exp(-0.05 / 0.5), s_gain = 1 - b_lp, sigma_ou = 0.04;
  const double expected_var = sigma_ou * sigma_ou * (1 - b_lp) * (1 + a_ou * b_lp) / ((1 + b_lp) * (1 - a_ou * b_lp));
  const double expected_step2 =
      s_gain * s_gain * (sigma_ou * sigma_ou + expected_var - 2 * sigma_ou * sigma_ou * s_gain * a_ou / (1 - a_ou * b_lp));
  // 20,000 samples with a correlation time of ≈ 30 steps: ≈ 800 independent ones, so the
  // estimates scatter by ≈ 2.5 % (1 s.e.); 8 % is three of them.
  EXPECT_NEAR(std::sqrt(sum2 / steps) / std::sqrt(expected_var), 1.0, 0.08);  // ≈ 0.0327 m
  EXPECT_NEAR(std::sqrt(step2 / steps) / std::sqrt(expected_step2), 1.0, 0.08);  // ≈ 2.3 mm
  RecordProperty("sigma_m", std::to_string(std::sqrt(sum2 / steps)));
  RecordProperty("step_rms_m", std::to_string(std::sqrt(step2 / steps)));
}

TEST(Sensing, ATargetChangeAppliesAtOnceThroughTheLatencyAndVelocitiesAreNoisy) {
  TaskConfig c = drone_hover();
  c.sensing.latency_s = 0.15;
  c.sensing.velocity_sigma_mps = 0.05;
  QuadTask task(c);
  std::vector<double> obs(11), before(11);
  task.reset(2, obs);
  const std::array<double, 4> command{0.2, 0.1, 0, 0.3};
  for (int k = 0; k < 5; ++k) task.step(command, obs);
  before = obs;
  const QuadTask::Target t = task.target();
  task.set_target(t.x_m + 1.0, t.y_m - 0.5, t.altitude_m + 0.25);
  task.observe(obs);  // the same (old) estimate, seen against the new target
  EXPECT_NEAR(obs[0], before[0] - 1.0, 1e-12);
  EXPECT_NEAR(obs[1], before[1] + 0.5, 1e-12);
  EXPECT_NEAR(obs[kDroneAltitude], before[kDroneAltitude] - 0.25, 1e-12);
  EXPECT_EQ(obs[4], before[4]);  // velocities are not re-drawn by observe()
  // White velocity noise: the estimate's velocity differs from the truth by ~0.05 m/s.
  QuadTask truth(drone_hover());
  TaskConfig noisy = drone_hover();
  noisy.sensing.velocity_sigma_mps = 0.05;
  QuadTask sensed(noisy);
  std::vector<double> a(11), b(11);
  truth.reset(3, a);
  sensed.reset(3, b);
  double sum2 = 0;
  for (int k = 0; k < 400; ++k) {
    truth.step(command, a);
    sensed.step(command, b);
    sum2 += (b[4] - a[4]) * (b[4] - a[4]);
    EXPECT_DOUBLE_EQ(b[0], a[0]);  // positions untouched
  }
  EXPECT_NEAR(std::sqrt(sum2 / 400), 0.05, 0.01);
}

TEST(Sensing, BadConfigurationIsRefusedByName) {
  TaskConfig c = drone_hover();
  c.sensing.latency_s = 3;
  EXPECT_THROW({ QuadTask t(c); }, std::invalid_argument);
  c = drone_hover();
  c.sensing.position_sigma_m = -1;
  EXPECT_THROW({ QuadTask t(c); }, std::invalid_argument);
}

TEST(Sensing, StepAllocatesNothing) {
  TaskConfig c = drone_hover();
  c.sensing = {0.04, 1.0, 0.5, 0.05, 0.1};
  QuadTask task(c);
  std::vector<double> obs(11);
  task.reset(1, obs);
  const std::array<double, 4> hold{0, 0, 0, 0};
  task.step(hold, obs);  // warm-up: ODE sizes its arena on the first step
  EXPECT_EQ(quadcrl::testing::allocations_during([&] {
              for (int k = 0; k < 100; ++k) task.step(hold, obs);
            }),
            0);
}

ScriptedPilotConfig exact_pilot() {
  ScriptedPilotConfig p;
  p.noise = 0;
  p.dead_zone = 0;
  p.resolution = 0;
  p.overshoot_rate_per_s = 0;
  return p;
}

TEST(ScriptedPilot, ReactsOnlyAfterItsDelay) {
  ScriptedPilot pilot(0.05, PilotPlane::kXy, exact_pilot());  // 0.2 s = 4 steps
  pilot.reset(1);
  std::vector<double> obs(11, 0.0), action(4);
  for (int k = 0; k < 3; ++k) pilot.act(obs, action);
  obs[0] = 1.0;  // the quadcopter is suddenly 1 m north of the target
  for (int k = 0; k < 4; ++k) {
    pilot.act(obs, action);
    EXPECT_EQ(action[1], 0.0) << "step " << k;
  }
  pilot.act(obs, action);
  EXPECT_GT(action[1], 0.1);  // pitch up (> 0) flies back south
  EXPECT_EQ(action[0], 0.0);
  EXPECT_EQ(action[3], 0.0);  // the XY pilot leaves the vertical stick alone
}

TEST(ScriptedPilot, TheGamePadHasADeadZoneAndSteps) {
  ScriptedPilotConfig p = exact_pilot();
  p.reaction_delay_s = 0;
  p.dead_zone = 0.05;
  p.resolution = 0.1;
  ScriptedPilot pilot(0.05, PilotPlane::kZ, p);
  pilot.reset(1);
  std::vector<double> obs(11, 0.0), action(4);
  obs[kDroneAltitude] = -0.02;  // a wish of 0.034: inside the dead zone
  pilot.act(obs, action);
  EXPECT_EQ(action[3], 0.0);
  obs[kDroneAltitude] = -0.2;  // a wish of 0.34: stepped to 0.3
  pilot.act(obs, action);
  EXPECT_NEAR(action[3], 0.3, 1e-12);
  EXPECT_EQ(action[0], 0.0);
  EXPECT_EQ(action[1], 0.0);
  p.dead_zone = 2;
  EXPECT_THROW(ScriptedPilot(0.05, PilotPlane::kZ, p), std::invalid_argument);
  EXPECT_THROW(parse_pilot_plane("up"), std::invalid_argument);
}

TEST(ScriptedPilot, FliesFromAnOffsetToTheTargetWithItsImperfections) {
  TaskConfig c = drone_hover();
  c.episode_s = 20;
  c.start_x_m = 1.2;
  c.start_y_m = -0.9;
  QuadTask task(c);
  ScriptedPilot pilot(task.spec().control_period_s, PilotPlane::kBoth);
  const Flight f = fly(task, pilot, 4);
  EXPECT_FALSE(f.metrics.left_area_at_s);
  const TrajectorySample& end = f.samples.back();
  EXPECT_LT(std::hypot(end.x_m, end.y_m), 0.25);
  EXPECT_EQ(f.action_names.size(), 4u);
}

std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const auto path = std::filesystem::temp_directory_path() / name;
  std::ofstream(path) << text;
  return path;
}

TEST(Waypoints, FileErrorsNameTheLine) {
  const auto good = write_file("wp_good.csv", "x_m,y_m,altitude_m,hold_s\n0,0,1.02,1\n0.8,0,1.02,0\n");
  EXPECT_EQ(load_waypoints(good).size(), 2u);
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
