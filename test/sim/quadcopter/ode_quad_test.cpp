// The ODE model's pole: on a joint it swings like the physical pendulum it is; free, it
// rests on the platform.
#include "sim/quadcopter/ode_quad.hpp"

#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "test/sim/quadcopter/flight_rig.hpp"

namespace quadcrl::sim {
namespace {

using testing::fly_for;
using testing::hover_state;

// A pendulum: with the body upside down the pole hangs below it. The body is held still by
// the model's own physics: 10^5 times heavier (and its inertia with it), its weight and the
// pole's carried by an external force, so that the pole's pull moves it by nothing that counts.
double measured_pole_period(const PoleParams& pole) {
  QuadParams params;
  params.mass_kg *= 1e5;
  for (double& inertia : params.inertia_kgm2) inertia *= 1e5;
  OdeQuad physics(params, PoleMount::kJoint, pole);
  QuadState s = hover_state(params, 50.0);
  s.attitude = Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX());
  s.rotor_speed_radps = {};
  physics.reset(s, 0.04, 0.0);
  const Eigen::Vector3d carried(0.0, 0.0, -(params.mass_kg + pole.mass_kg) * params.gravity_mps2);  // NED: up is −z
  double previous = physics.pole_state().com_m.y() - s.position_m.y();
  std::vector<double> crossings;
  for (int k = 0; k < 10000 && crossings.size() < 7; ++k) {
    physics.step(RotorSpeeds{}, carried, 0.001);
    const double offset = physics.pole_state().com_m.y() - s.position_m.y();
    if ((previous < 0) != (offset < 0)) crossings.push_back((k + previous / (previous - offset)) * 0.001);
    previous = offset;
  }
  EXPECT_EQ(crossings.size(), 7u);
  EXPECT_LT((physics.state().position_m - s.position_m).norm(), 1e-4) << "the body moved";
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
