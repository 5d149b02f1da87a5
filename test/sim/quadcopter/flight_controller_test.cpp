// The flight controller: the AR.Drone command interface's attitude step reaches 63 % in
// 0.10–0.14 s like the real drone; the acceleration interface keeps its tilt and its altitude
// integrator within their limits.
#include "sim/quadcopter/flight_controller.hpp"

#include <cmath>

#include <gtest/gtest.h>

#include "sim/quadcopter/ode_quad.hpp"
#include "test/sim/quadcopter/flight_rig.hpp"

namespace quadcrl::sim {
namespace {

using testing::fly_for;
using testing::hover_state;
using testing::kPhysicsDt_s;

TEST(DroneCommand, AttitudeStepRespondsLikeTheArDrone) {
  const QuadParams params;
  OdeQuad physics(params);
  physics.reset(hover_state(params));
  FlightController controller(params, {});
  const DroneCommand step{.roll = 0.5};
  const double target = 0.5 * controller.config().drone_max_tilt_rad;
  double t = 0.0;
  while (euler_from_rotation(physics.state().attitude.toRotationMatrix()).roll_rad < (1.0 - std::exp(-1.0)) * target) {
    fly_for(physics, controller, step, kPhysicsDt_s);
    t += kPhysicsDt_s;
    ASSERT_LT(t, 1.0);
  }
  EXPECT_GE(t, 0.10);
  EXPECT_LE(t, 0.14);
}

TEST(AccelCommand, ALargeAccelerationTiltsNoFurtherThanTheLimit) {
  const QuadParams params;
  OdeQuad physics(params);
  physics.reset(hover_state(params));
  FlightController controller(params, {});
  double max_pitch = 0.0;
  for (int k = 0; k < 500; ++k) {
    fly_for(physics, controller, AccelCommand{.ax_mps2 = 50.0}, kPhysicsDt_s);
    max_pitch = std::max(max_pitch, std::abs(euler_from_rotation(physics.state().attitude.toRotationMatrix()).pitch_rad));
  }
  // atan(50 / g) would be 79°; the limit is 20° (the attitude loop overshoots it a little).
  EXPECT_GT(max_pitch, 0.9 * controller.config().max_tilt_rad);
  EXPECT_LT(max_pitch, 1.1 * controller.config().max_tilt_rad);
}

// Held 0.6 m below its altitude, the integrator reaches its limit after 1.7 s: the motors it
// then commands at the target are the same after 2 s held as after 10 s.
TEST(AccelCommand, TheAltitudeIntegratorStopsAtItsLimit) {
  const QuadParams params;
  const QuadState below = hover_state(params, 5.1 - 0.6), at_target = hover_state(params, 5.1);
  const auto after_held = [&](double seconds) {
    FlightController controller(params, {});
    for (int k = 0; k < std::lround(seconds / kPhysicsDt_s); ++k) controller.motor_commands(below, AccelCommand{}, kPhysicsDt_s);
    return controller.motor_commands(at_target, AccelCommand{}, kPhysicsDt_s);
  };
  const RotorSpeeds two_s = after_held(2.0), ten_s = after_held(10.0), none = after_held(0.0);
  for (int i = 0; i < kRotorCount; ++i) {
    EXPECT_DOUBLE_EQ(two_s[i], ten_s[i]) << "rotor " << i;
    EXPECT_GT(two_s[i], none[i]) << "rotor " << i << ": the integrator did not act";
  }
}

}  // namespace
}  // namespace quadcrl::sim
