#include "sim/quadcopter/quad_state.hpp"

#include <numbers>

#include <gtest/gtest.h>

namespace quadcrl::sim {
namespace {

TEST(Euler, RoundTripsThroughTheQuaternion) {
  const EulerAngles e{0.3, -0.2, 2.5};
  const EulerAngles back = euler_from_rotation(quaternion_from_euler(e).toRotationMatrix());
  EXPECT_NEAR(back.roll_rad, e.roll_rad, 1e-12);
  EXPECT_NEAR(back.pitch_rad, e.pitch_rad, 1e-12);
  EXPECT_NEAR(back.yaw_rad, e.yaw_rad, 1e-12);
}

TEST(Euler, RateConversionsAreInverse) {
  const EulerAngles e{0.2, 0.4, -1.0};
  const Eigen::Vector3d pqr(0.5, -0.3, 0.8);
  const Eigen::Vector3d back = body_rates_from_euler_rates(e, euler_rates_from_body_rates(e, pqr));
  EXPECT_LT((back - pqr).norm(), 1e-12);
}

TEST(Euler, PositiveRollTiltsThrustTowardsEast) {
  // Thrust is along -z_B; with roll > 0 its world y component is positive (east).
  const Eigen::Vector3d thrust_dir = quaternion_from_euler({0.1, 0.0, 0.0}) * Eigen::Vector3d(0, 0, -1);
  EXPECT_GT(thrust_dir.y(), 0.0);
  const Eigen::Vector3d pitched = quaternion_from_euler({0.0, 0.1, 0.0}) * Eigen::Vector3d(0, 0, -1);
  EXPECT_LT(pitched.x(), 0.0);  // nose up tilts thrust backwards
}

TEST(WrapAngle, MapsIntoHalfOpenInterval) {
  EXPECT_NEAR(wrap_angle(3.0 * std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_angle(-std::numbers::pi), std::numbers::pi, 1e-12);
  EXPECT_NEAR(wrap_angle(0.5), 0.5, 1e-15);
}

}  // namespace
}  // namespace quadcrl::sim
