// The flight controller's AR.Drone command interface: the attitude step reaches 63 % in
// 0.10–0.14 s like the real drone.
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

}  // namespace
}  // namespace quadcrl::sim
