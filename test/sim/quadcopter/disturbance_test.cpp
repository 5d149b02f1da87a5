#include "sim/quadcopter/disturbance.hpp"

#include <cmath>
#include <stdexcept>

#include <gtest/gtest.h>

namespace quadcrl::sim {
namespace {

TEST(Disturbance, OffByDefault) {
  Disturbance d(DisturbanceConfig{});
  d.reset(1);
  RotorSpeeds w{100, 200, 300, 400};
  d.perturb(w);
  EXPECT_EQ(w, (RotorSpeeds{100, 200, 300, 400}));
  EXPECT_EQ(d.next_force(0.002), Eigen::Vector3d::Zero());
}

TEST(Disturbance, GustsAreStationaryOrnsteinUhlenbeckAroundTheWind) {
  DisturbanceConfig c;
  c.wind_force_n = {0.4, 0.0, 0.0};
  c.gust_sigma_n = 0.2;
  c.gust_time_constant_s = 0.5;
  Disturbance d(c);
  d.reset(42);
  const int n = 400000;  // 800 s at 500 Hz: ~1600 correlation times
  double sum = 0, sum2 = 0, lag_sum = 0, previous = 0;
  const int lag = 250;  // one time constant
  std::vector<double> history(lag, 0.0);
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d f = d.next_force(0.002);
    EXPECT_EQ(f.z(), 0.0);
    const double gust = f.x() - 0.4;
    sum += gust;
    sum2 += gust * gust;
    if (k >= lag) lag_sum += gust * history[k % lag];
    history[k % lag] = gust;
    previous = gust;
  }
  (void)previous;
  const double variance = sum2 / n - (sum / n) * (sum / n);
  EXPECT_NEAR(std::sqrt(variance), 0.2, 0.02);
  // Autocorrelation after one time constant is e^-1.
  EXPECT_NEAR(lag_sum / (n - lag) / variance, std::exp(-1.0), 0.08);
}

TEST(Disturbance, ActuatorNoiseHasTheConfiguredSpread) {
  DisturbanceConfig c;
  c.actuator_noise = 0.05;
  Disturbance d(c);
  d.reset(3);
  double sum2 = 0;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    RotorSpeeds w{1000, 1000, 1000, 1000};
    d.perturb(w);
    sum2 += (w[0] / 1000 - 1) * (w[0] / 1000 - 1);
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.05, 0.003);
}

// A reset to a seed gives the same gusts whatever was drawn before it (an odd number of
// normal draws leaves one cached in the distribution).
TEST(Disturbance, TheSameSeedGivesTheSameGustsWhateverCameBefore) {
  DisturbanceConfig c;
  c.gust_sigma_n = 0.2;
  c.gust_vertical = true;
  Disturbance d(c);
  const auto gusts_from = [&](std::uint64_t seed) {
    d.reset(seed);
    std::vector<Eigen::Vector3d> forces;
    for (int k = 0; k < 5; ++k) forces.push_back(d.next_force(0.002));
    return forces;
  };
  const auto first = gusts_from(9);
  d.reset(1);  // three normal draws: one left cached
  EXPECT_EQ(gusts_from(9), first);
}

TEST(Disturbance, BadConfigurationIsRefused) {
  DisturbanceConfig c;
  c.gust_time_constant_s = 0.0;
  EXPECT_THROW(Disturbance{c}, std::invalid_argument);
  c = {};
  c.wind_force_n.x() = std::nan("");
  EXPECT_THROW(Disturbance{c}, std::invalid_argument);
  c = {};
  c.actuator_noise = 1.5;
  EXPECT_THROW(Disturbance{c}, std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::sim
