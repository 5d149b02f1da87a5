// The rotor model: which way each rotor pushes, the mixer as the wrench's inverse, the
// motors' first-order lag.
#include "sim/quadcopter/rotor_model.hpp"

#include <cmath>

#include <gtest/gtest.h>

namespace quadcrl::sim {
namespace {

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

}  // namespace
}  // namespace quadcrl::sim
