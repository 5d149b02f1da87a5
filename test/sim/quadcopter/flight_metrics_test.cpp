#include "sim/quadcopter/flight_metrics.hpp"

#include <cmath>
#include <numbers>

#include <gtest/gtest.h>

#include "sim/quadcopter/baseline_controllers.hpp"
#include "sim/quadcopter/flight_runner.hpp"

namespace quadcrl::sim {
namespace {

TEST(Absement, OfAConstantOffsetIsOffsetTimesDuration) {
  const std::vector<double> p(201, -0.25);  // 10 s at 20 Hz
  EXPECT_NEAR(absement(p, 0.05), 2.5, 1e-12);
}

TEST(Absement, OfASineIsTwoOverPiPerUnitAmplitudeAndTime) {
  std::vector<double> p;
  for (int k = 0; k <= 4000; ++k) p.push_back(0.1 * std::sin(2.0 * std::numbers::pi * k * 0.005));  // 20 s, 1 Hz
  EXPECT_NEAR(absement(p, 0.005), 0.1 * 20.0 * 2.0 / std::numbers::pi, 5e-4);                       // trapezoid error
}

TEST(Stability, IsZeroForASteadyOffsetAndTheSpreadOfWindowAbsements) {
  EXPECT_NEAR(stability(std::vector<double>(241, 0.3), 0.05), 0.0, 1e-12);  // 12 s
  // Four 3-s windows at offsets 0, 1, 0, 1 m: window absements 0, 3, 0, 3 → σ = 1.5.
  std::vector<double> p;
  for (int w = 0; w < 4; ++w)
    for (int k = 0; k < 60; ++k) p.push_back(w % 2 ? 1.0 : 0.0);
  p.push_back(1.0);
  // The window boundaries are shared samples, so the steps smear half a sample into each.
  EXPECT_NEAR(stability(p, 0.05), 1.5, 0.05);
}

TEST(StandardDeviation, IsThePopulationFormula) {
  EXPECT_DOUBLE_EQ(standard_deviation({1.0, 3.0}), 1.0);
  EXPECT_DOUBLE_EQ(standard_deviation({2.0}), 0.0);
}

TEST(Fly, KeepsFlyingAfterLeavingTheSquareAndReportsWhen) {
  TaskConfig c;
  c.episode_s = 20.0;
  c.disturbance.wind_force_n = {0.4, 0.0, 0.0};
  QuadTask task(c);
  NoController none;
  const Flight flight = fly(task, none, 1);
  ASSERT_TRUE(flight.metrics.left_area_at_s.has_value());
  EXPECT_LT(*flight.metrics.left_area_at_s, 20.0);
  EXPECT_DOUBLE_EQ(flight.metrics.survived_s, *flight.metrics.left_area_at_s);
  EXPECT_EQ(flight.samples.size(), 401u);  // the whole 20 s, at 20 Hz, plus t = 0
  EXPECT_GT(flight.samples.back().x_m, 2.5);
}

}  // namespace
}  // namespace quadcrl::sim
