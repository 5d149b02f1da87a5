// The ODE simulator against the CVODE reference model on the same scripted flight.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "sim/quadcopter/cvode_quad.hpp"
#include "sim/quadcopter/ode_quad.hpp"
#include "test/sim/quadcopter/flight_rig.hpp"

namespace quadcrl::sim {
namespace {

using testing::fly_for;
using testing::hover_state;

// Climb from 4 m to and hold 5.1 m; at 1.5 s a step to ẍ = 0.5 m/s²; at 3 s a 30° yaw step.
QuadState scripted_flight(QuadPhysics& physics) {
  const QuadParams params;
  physics.reset(hover_state(params, 4.0));
  FlightController controller(params, {});
  fly_for(physics, controller, AccelCommand{}, 1.5);
  fly_for(physics, controller, AccelCommand{0.5, 0.0}, 1.5);
  controller.set_heading(30.0 * std::numbers::pi / 180.0);
  fly_for(physics, controller, AccelCommand{0.5, 0.0}, 2.0);
  return physics.state();
}

TEST(OdeVsCvode, ScriptedFlightAgreesAfterFiveSeconds) {
  const QuadParams params;
  OdeQuad ode(params);
  CvodeQuad cvode(params);
  const QuadState a = scripted_flight(ode);
  const QuadState b = scripted_flight(cvode);

  // The flight did what the script says, so the comparison is not of two idle hovers.
  EXPECT_NEAR(-b.position_m.z(), 5.1, 0.1);
  EXPECT_GT(b.velocity_mps.x(), 0.8);
  EXPECT_NEAR(euler_from_rotation(b.attitude.toRotationMatrix()).yaw_rad, 30.0 * std::numbers::pi / 180.0, 0.05);

  // docs/simulator.md's claim: they agree to 0.6 mm and 0.001°.
  EXPECT_LT((a.position_m - b.position_m).norm(), 0.6e-3)
      << "ODE " << a.position_m.transpose() << " vs CVODE " << b.position_m.transpose();
  const double attitude_error_deg = a.attitude.angularDistance(b.attitude) * 180.0 / std::numbers::pi;
  EXPECT_LT(attitude_error_deg, 0.001);
  RecordProperty("position_error_m", std::to_string((a.position_m - b.position_m).norm()));
  RecordProperty("attitude_error_deg", std::to_string(attitude_error_deg));
}

TEST(CvodeQuad, ConservesAngularMomentumOfAFreeSpinningBody) {
  QuadParams params;
  params.gravity_mps2 = 0.0;
  params.rotational_drag_nmsprad = 0.0;
  CvodeQuad cvode(params);
  QuadState s;
  s.body_rate_radps = {3.0, 0.1, 1.0};  // near the intermediate axis: a tumbling motion
  cvode.reset(s);
  const Eigen::Vector3d inertia(params.inertia_kgm2[0], params.inertia_kgm2[1], params.inertia_kgm2[2]);
  const Eigen::Vector3d l0 = s.attitude * inertia.cwiseProduct(s.body_rate_radps);
  for (int k = 0; k < 1000; ++k) cvode.step(RotorSpeeds{}, Eigen::Vector3d::Zero(), 0.002);
  const QuadState& e = cvode.state();
  const Eigen::Vector3d l1 = e.attitude * inertia.cwiseProduct(e.body_rate_radps);
  EXPECT_LT((l1 - l0).norm(), 1e-6 * l0.norm());
}

}  // namespace
}  // namespace quadcrl::sim
