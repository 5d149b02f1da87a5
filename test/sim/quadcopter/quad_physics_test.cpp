// The QuadPhysics interface: both backends (ODE and CVODE) against analytic results.
#include <cmath>
#include <memory>
#include <numbers>

#include <gtest/gtest.h>

#include "sim/quadcopter/cvode_quad.hpp"
#include "sim/quadcopter/ode_quad.hpp"
#include "test/sim/quadcopter/flight_rig.hpp"

namespace quadcrl::sim {
namespace {

using testing::fly_for;
using testing::hover_state;
using testing::kPhysicsDt_s;

enum class Backend { kOde, kCvode };

std::unique_ptr<QuadPhysics> make(Backend b, const QuadParams& p) {
  if (b == Backend::kOde) return std::make_unique<OdeQuad>(p);
  return std::make_unique<CvodeQuad>(p);
}

class PhysicsTest : public ::testing::TestWithParam<Backend> {};

TEST_P(PhysicsTest, HoverRotorSpeedsMatchWeight) {
  const QuadParams params;
  auto physics = make(GetParam(), params);
  physics->reset(hover_state(params));
  FlightController controller(params, {});
  fly_for(*physics, controller, AccelCommand{}, 8.0);
  const double expected = std::sqrt(params.mass_kg * params.gravity_mps2 / (4.0 * params.thrust_coefficient()));
  for (double w : physics->state().rotor_speed_radps) EXPECT_NEAR(w, expected, 0.01 * expected);
  EXPECT_NEAR(-physics->state().position_m.z(), 5.1, 0.01);
}

TEST_P(PhysicsTest, FreeFallWithMotorsOffAcceleratesAtG) {
  QuadParams params;
  params.drag_nspm = {0.0, 0.0, 0.0};  // a vacuum, so the fall is pure gravity
  auto physics = make(GetParam(), params);
  physics->reset(QuadState{.position_m = {0, 0, -100.0}});
  const RotorSpeeds off{};
  const int steps = 500;
  for (int k = 0; k < steps; ++k) physics->step(off, Eigen::Vector3d::Zero(), kPhysicsDt_s);
  const double t = steps * kPhysicsDt_s;
  EXPECT_NEAR(physics->state().velocity_mps.z() / t, params.gravity_mps2, 1e-3 * params.gravity_mps2);
  EXPECT_NEAR(physics->state().velocity_mps.head<2>().norm(), 0.0, 1e-12);
}

TEST_P(PhysicsTest, HeldTiltGivesGTanThetaAtConstantAltitude) {
  QuadParams params;
  params.drag_nspm = {0.0, 0.0, 0.0};  // "before drag builds up", exactly
  auto physics = make(GetParam(), params);
  physics->reset(hover_state(params));
  FlightController controller(params, {});
  for (double tilt_deg : {5.0, 10.0, 15.0}) {
    const double a = params.gravity_mps2 * std::tan(tilt_deg * std::numbers::pi / 180.0);
    physics->reset(hover_state(params));
    controller.reset();
    fly_for(*physics, controller, AccelCommand{a, 0.0}, 1.5);  // let the tilt settle
    const Eigen::Vector3d v0 = physics->state().velocity_mps;
    const double pitch = euler_from_rotation(physics->state().attitude.toRotationMatrix()).pitch_rad;
    const double window_s = 0.5;
    fly_for(*physics, controller, AccelCommand{a, 0.0}, window_s);
    const Eigen::Vector3d accel = (physics->state().velocity_mps - v0) / window_s;
    EXPECT_NEAR(accel.x(), -params.gravity_mps2 * std::tan(pitch), 0.02 * a) << tilt_deg << "°";
    EXPECT_NEAR(accel.x(), a, 0.02 * a) << "commanded acceleration at " << tilt_deg << "°";
    EXPECT_NEAR(accel.z(), 0.0, 0.02 * a) << "altitude held at " << tilt_deg << "°";
  }
}

TEST_P(PhysicsTest, DroneCommandSignsFollowNedConventions) {
  const QuadParams params;
  auto physics = make(GetParam(), params);
  FlightController controller(params, {});
  auto fly = [&](const DroneCommand& c) {
    physics->reset(hover_state(params));
    controller.reset();
    fly_for(*physics, controller, c, 1.0);
    return physics->state();
  };
  const QuadState roll = fly({.roll = 0.5});
  EXPECT_GT(euler_from_rotation(roll.attitude.toRotationMatrix()).roll_rad, 0.05);  // right side down
  EXPECT_GT(roll.velocity_mps.y(), 0.3);                                            // drifts east (right)
  const QuadState pitch = fly({.pitch = 0.5});
  EXPECT_GT(euler_from_rotation(pitch.attitude.toRotationMatrix()).pitch_rad, 0.05);  // nose up
  EXPECT_LT(pitch.velocity_mps.x(), -0.3);                                            // backwards
  const QuadState yaw = fly({.yaw_rate = 0.5});
  EXPECT_GT(euler_from_rotation(yaw.attitude.toRotationMatrix()).yaw_rad, 0.5);  // turns right (clockwise from above)
  const QuadState climb = fly({.vertical_speed = 1.0});
  EXPECT_LT(climb.velocity_mps.z(), -0.6);  // up is -z in NED
}

INSTANTIATE_TEST_SUITE_P(Backends, PhysicsTest, ::testing::Values(Backend::kOde, Backend::kCvode),
                         [](const auto& info) { return info.param == Backend::kOde ? "Ode" : "Cvode"; });

}  // namespace
}  // namespace quadcrl::sim
