#include "policy/networks/value_function.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace quadcrl::policy {
namespace {

TEST(ValueFunction, LbfgsLowersTheLossOnAFixedBatch) {
  for (Trunk trunk : {Trunk::kMlp, Trunk::kLstm}) {
    ValueFunction value({trunk, 2, 16, 16, 1});
    std::vector<float> phi(value.parameter_count());
    value.initialize(phi, 1);
    ValueBatch b;
    b.steps = 30;
    b.batch = 4;
    std::mt19937_64 rng(2);
    std::normal_distribution<float> normal;
    b.observations = Matrix<float>::NullaryExpr(2, 120, [&] { return normal(rng); });
    for (int k = 0; k < 120; ++k) {
      b.continues.push_back(k < 4 ? 0.0f : 1.0f);
      b.weights.push_back(1.0f);
      b.targets.push_back(5.0f * std::sin(b.observations(0, k)) - 20.0f);
    }
    const ValueFitStats s = value.fit(phi, b, {50, 0.0});
    EXPECT_LT(s.loss_after, 0.05 * s.loss_before) << trunk_name(trunk);
    // φ now holds the best point: its loss is what fit() reported.
    NetworkCache<float> cache;
    std::vector<float> grad(value.parameter_count());
    EXPECT_NEAR(value.loss_gradient(phi.data(), b, cache, grad.data()), s.loss_after, 1e-3 * s.loss_after + 1e-6);
  }
}

TEST(ValueFunction, RequiresOneOutput) { EXPECT_THROW(ValueFunction({Trunk::kMlp, 2, 4, 4, 2}), std::invalid_argument); }

}  // namespace
}  // namespace quadcrl::policy
