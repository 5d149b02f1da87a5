// The teacher's reaction delay estimated from a demonstration: a synthetic pilot with a
// known delay flies a point mass with a human's imperfections (noisy hands, a pad's dead
// zone and resolution, saturation, a noisy velocity), and the estimate recovers the delay
// within one control step.
#include "policy/soiam/teacher_delay.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace quadcrl::policy::soiam {
namespace {

constexpr double kDt = 0.05;  // 20 Hz

float pad(double intended, std::mt19937_64& rng) {
  std::normal_distribution<double> hands(0.0, 0.03);
  double stick = std::clamp(intended + hands(rng), -1.0, 1.0);
  if (std::abs(stick) < 0.05) stick = 0;                     // dead zone
  return static_cast<float>(std::round(stick * 128) / 128);  // resolution
}

// One 10-s episode from a random start in the xy plane: a PD pilot that reacts to what it saw
// `delay` steps ago, the point mass accelerating by its command (a tilt).
std::vector<Sample> episode(int delay, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> start(-1.5, 1.5);
  std::normal_distribution<double> noise(0.0, 1.0);
  double p[2] = {start(rng), start(rng)}, v[2] = {0, 0};
  struct Seen {
    double x, y, vx, vy;  // the velocity estimate is noisy
  };
  std::vector<Seen> seen;
  std::vector<Sample> flown;
  for (int t = 0; t < 200; ++t) {
    seen.push_back({p[0], p[1], v[0] + 0.05 * noise(rng), v[1] + 0.05 * noise(rng)});
    const Seen& s = seen[static_cast<std::size_t>(std::max(0, t - delay))];
    Sample now{static_cast<float>(p[0]), static_cast<float>(p[1]), 0, 0, 0, 0};
    now.pitch = pad(-0.4 * s.x - 0.4 * s.vx, rng);
    now.roll = pad(-0.4 * s.y - 0.4 * s.vy, rng);
    flown.push_back(now);
    const double command[2] = {now.pitch, now.roll};
    for (int axis = 0; axis < 2; ++axis) {
      v[axis] += 2.0 * command[axis] * kDt + 0.02 * noise(rng);  // a gusty world
      p[axis] += v[axis] * kDt;
    }
  }
  return flown;
}

int estimated(int delay) {
  TeacherDelayEstimator estimator;
  for (std::uint64_t e = 0; e < 30; ++e) estimator.add(episode(delay, 1000 * static_cast<std::uint64_t>(delay) + e));
  return estimator.estimate().steps;
}

TEST(TeacherDelay, RecoversAKnownDelayWithinOneControlStep) {
  for (int delay : {0, 2, 4, 7}) EXPECT_NEAR(estimated(delay), delay, 1) << "true delay " << delay << " steps";
}

TEST(TeacherDelay, RefusesADemonstrationWithNothingToFit) {
  TeacherDelayEstimator estimator;
  EXPECT_THROW(estimator.estimate(), std::invalid_argument);
  std::vector<Sample> still(100);  // the sticks at rest throughout
  estimator.add(still);
  EXPECT_THROW(estimator.estimate(), std::invalid_argument);
  EXPECT_THROW(TeacherDelayEstimator(kMaxTeacherDelaySteps + 1), std::invalid_argument);
}

}  // namespace
}  // namespace quadcrl::policy::soiam
