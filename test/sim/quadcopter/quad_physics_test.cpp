// Physics of both backends against analytic results.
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

TEST(RotorModel, RawRotorSpeedsPushTheBodyTheRightWay) {
  const QuadParams params;
  const RotorModel rotors(params);
  const double w = params.hover_rotor_speed_radps();
  // Rotors 1 and 4 are on the right: speeding them up rolls left (negative roll torque).
  EXPECT_LT(rotors.wrench({1.1 * w, w, w, 1.1 * w}).torque_nm.x(), 0.0);
  // Rotors 1 and 3 are in front: speeding them up pitches the nose up.
  EXPECT_GT(rotors.wrench({1.1 * w, w, 1.1 * w, w}).torque_nm.y(), 0.0);
  // Rotors 1 and 2 turn counter-clockwise seen from above: their drag yaws the body right.
  EXPECT_GT(rotors.wrench({1.1 * w, 1.1 * w, w, w}).torque_nm.z(), 0.0);
  EXPECT_NEAR(rotors.wrench({w, w, w, w}).force_n.z(), -params.mass_kg * params.gravity_mps2, 1e-9);
}

TEST(RotorModel, MixerInvertsTheWrenchWhenUnsaturated) {
  const QuadParams params;
  const RotorModel rotors(params);
  const double thrust = params.mass_kg * params.gravity_mps2;
  const Eigen::Vector3d torque(0.01, -0.02, 0.003);
  const BodyWrench w = rotors.wrench(rotors.mix(thrust, torque));
  EXPECT_NEAR(-w.force_n.z(), thrust, 1e-9);
  EXPECT_NEAR((w.torque_nm - torque).norm(), 0.0, 1e-9);
}

TEST(RotorModel, MotorLagIsExactFirstOrder) {
  const QuadParams params;
  const RotorModel rotors(params);
  RotorSpeeds speed{};
  const RotorSpeeds command{1000, 1000, 1000, 1000};
  rotors.advance_motors(speed, command, params.motor_time_constant_s);
  EXPECT_NEAR(speed[0], 1000.0 * (1.0 - std::exp(-1.0)), 1e-9);
}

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

// A pendulum: with the body upside down and held, the pole hangs below it.
double measured_pole_period(const PoleParams& pole) {
  const QuadParams params;
  OdeQuad physics(params, PoleMount::kJoint, pole);
  QuadState s = hover_state(params, 50.0);
  s.attitude = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX());
  physics.reset(s, 0.04, 0.0);
  physics.hold_body_fixed();
  double previous = physics.pole_state().com_m.y() - s.position_m.y();
  std::vector<double> crossings;
  for (int k = 0; k < 10000 && crossings.size() < 7; ++k) {
    physics.step(RotorSpeeds{}, Eigen::Vector3d::Zero(), 0.001);
    const double offset = physics.pole_state().com_m.y() - s.position_m.y();
    if ((previous < 0) != (offset < 0)) crossings.push_back((k + previous / (previous - offset)) * 0.001);
    previous = offset;
  }
  EXPECT_EQ(crossings.size(), 7u);
  return (crossings.back() - crossings.front()) / 3.0;  // 6 half periods
}

TEST(Pole, SmallAnglePeriodMatchesThePhysicalPendulum) {
  const PoleParams pole;
  // Independent of PoleParams' helpers: uniform rod plus tip mass placing the centre of
  // mass at 0.62 m on a 1.15 m pole.
  const double L = pole.length_m, d = pole.com_from_base_m, m = pole.mass_kg;
  const double tip = m * (d - L / 2) / (L / 2), rod = m - tip;
  const double inertia_about_base = rod * L * L / 3.0 + tip * L * L;
  const double period = 2.0 * std::numbers::pi * std::sqrt(inertia_about_base / (m * 9.81 * d));
  EXPECT_NEAR(measured_pole_period(pole), period, 0.02 * period);
}

TEST(Pole, FreePoleStaysOnThePlatformWhileHovering) {
  const QuadParams params;
  const PoleParams pole;
  OdeQuad physics(params, PoleMount::kFree, pole);
  physics.reset(hover_state(params), 0.0, 0.0);
  FlightController controller(params, {.payload_kg = pole.mass_kg});
  fly_for(physics, controller, AccelCommand{}, 1.0);
  // Rests on the platform: neither sinks through it nor jumps off it, and the payload is
  // carried at the held altitude.
  const PoleState p = physics.pole_state();
  const Eigen::Vector3d body = physics.state().position_m;
  EXPECT_NEAR(p.base_m.z() - body.z(), -pole.mount_height_m, 2e-3);
  EXPECT_NEAR(p.top_m.z() - body.z(), -(pole.mount_height_m + pole.length_m), 2e-3);
  EXPECT_NEAR(-body.z(), 5.1, 0.01);
}

}  // namespace
}  // namespace quadcrl::sim
