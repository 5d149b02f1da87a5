// The scripted pilot of the demonstrations: its reaction delay, the game pad's dead zone and
// resolution, and a flight from an offset to the target with its imperfections.
#include "sim/pilots/scripted_pilot.hpp"

#include <cmath>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "sim/quadcopter/flight_runner.hpp"
#include "test/sim/quadcopter/flight_rig.hpp"

namespace quadcrl::sim {
namespace {

using testing::drone_hover;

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

}  // namespace
}  // namespace quadcrl::sim
