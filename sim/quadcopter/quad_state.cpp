#include "sim/quadcopter/quad_state.hpp"

#include <cmath>
#include <numbers>

namespace quadcrl::sim {

EulerAngles euler_from_rotation(const Eigen::Matrix3d& r) {
  const double s = std::clamp(-r(2, 0), -1.0, 1.0);
  return {std::atan2(r(2, 1), r(2, 2)), std::asin(s), std::atan2(r(1, 0), r(0, 0))};
}

Eigen::Quaterniond quaternion_from_euler(const EulerAngles& e) {
  return Eigen::AngleAxisd(e.yaw_rad, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(e.pitch_rad, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(e.roll_rad, Eigen::Vector3d::UnitX());
}

Eigen::Vector3d euler_rates_from_body_rates(const EulerAngles& e, const Eigen::Vector3d& pqr) {
  const double sphi = std::sin(e.roll_rad), cphi = std::cos(e.roll_rad);
  const double ttheta = std::tan(e.pitch_rad), ctheta = std::cos(e.pitch_rad);
  const double q = pqr.y(), r = pqr.z();
  return {pqr.x() + (sphi * q + cphi * r) * ttheta, cphi * q - sphi * r, (sphi * q + cphi * r) / ctheta};
}

Eigen::Vector3d body_rates_from_euler_rates(const EulerAngles& e, const Eigen::Vector3d& rates) {
  const double sphi = std::sin(e.roll_rad), cphi = std::cos(e.roll_rad);
  const double stheta = std::sin(e.pitch_rad), ctheta = std::cos(e.pitch_rad);
  return {rates.x() - stheta * rates.z(), cphi * rates.y() + sphi * ctheta * rates.z(),
          -sphi * rates.y() + cphi * ctheta * rates.z()};
}

double wrap_angle(double rad) {
  rad = std::remainder(rad, 2.0 * std::numbers::pi);
  return rad <= -std::numbers::pi ? rad + 2.0 * std::numbers::pi : rad;
}

}  // namespace quadcrl::sim
