// What the tests of exact resume compare: two checkpoints must hold the same training state
// bit for bit — θ, φ, the normaliser's statistics and the counters but wall time.
#pragma once

#include <gtest/gtest.h>

#include "policy/checkpoint.hpp"

namespace quadcrl::test {

inline void expect_same_training_state(const policy::Checkpoint& actual, const policy::Checkpoint& expected) {
  EXPECT_EQ(actual.theta, expected.theta);
  EXPECT_EQ(actual.phi, expected.phi);
  EXPECT_EQ(actual.normalizer.count(), expected.normalizer.count());
  EXPECT_EQ(actual.normalizer.mean(), expected.normalizer.mean());
  EXPECT_EQ(actual.normalizer.sum_of_squares(), expected.normalizer.sum_of_squares());
  EXPECT_EQ(actual.counters.env_steps, expected.counters.env_steps);
  EXPECT_EQ(actual.counters.updates, expected.counters.updates);
  EXPECT_EQ(actual.counters.episodes, expected.counters.episodes);
}

}  // namespace quadcrl::test
