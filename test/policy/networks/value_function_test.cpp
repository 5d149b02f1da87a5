#include "policy/networks/value_function.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "test/allocation_counter.hpp"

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

// A batch of `batch` sequences of `steps` steps with episode starts, in the shape rollouts pack.
ValueBatch sequences(int inputs, int steps, int batch, std::uint64_t seed) {
  ValueBatch b;
  b.steps = steps;
  b.batch = batch;
  const int n = steps * batch;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal;
  b.observations = Matrix<float>::NullaryExpr(inputs, n, [&] { return normal(rng); });
  for (int k = 0; k < n; ++k) {
    b.continues.push_back(k < batch || k % 37 == 0 ? 0.0f : 1.0f);
    b.weights.push_back(k % 11 == 0 ? 0.0f : 1.0f);
    b.targets.push_back(3.0f * std::tanh(b.observations(0, k)) + normal(rng));
  }
  return b;
}

// L-BFGS evaluates the loss and gradient over and over: after the first evaluation (which
// sizes the network cache), none allocates. (LBFGSpp itself allocates per iteration.)
TEST(ValueFunction, FitsEvaluationsAllocateNothing) {
  const ValueFunction value({Trunk::kLstm, 11, 128, 128, 1});
  const ValueBatch b = sequences(11, 100, 8, 3);
  std::vector<float> phi(value.parameter_count());
  value.initialize(phi, 1);
  const ValueFitConfig config{20, 1e-6, 0};
  ValueFitObjective objective(value, b, config, nullptr);
  Eigen::VectorXd x = Eigen::Map<const Vector<float>>(phi.data(), value.parameter_count()).cast<double>();
  Eigen::VectorXd grad(x.size());
  objective(x, grad);
  EXPECT_EQ(quadcrl::testing::allocations_during([&] {
              for (int k = 0; k < 3; ++k) {
                x -= 1e-3 * grad;  // a lower loss each time, so the best point is copied too
                objective(x, grad);
              }
            }),
            0);
  EXPECT_EQ(objective.best().evaluations(), 4);
  EXPECT_LT(objective.best().loss(), objective.best().first_loss());
}

// The fit's windows start from the states of the pass that predicted V at φ: with those
// predictions as targets the windowed loss at φ is zero (it would not be from zero states).
TEST(ValueFunction, FitBatchWindowsStartFromThePredictingPass) {
  const ValueFunction value({Trunk::kLstm, 3, 8, 8, 1});
  std::vector<float> phi(value.parameter_count());
  value.initialize(phi, 2);
  ValueBatch full = sequences(3, 40, 3, 4);
  NetworkCache<float> pass;
  value.predict(phi.data(), full.observations, full.steps, full.batch, full.continues, full.targets, pass);
  ValueFitConfig config;
  config.window = 7;
  config.subsample = 2;
  ValueBatch windowed;
  fit_batch(full, pass, config, 1, windowed);
  EXPECT_EQ(windowed.steps, 7);
  EXPECT_EQ(windowed.batch, 3 * 3);  // windows 1, 3, 5 of the 6 of each sequence
  NetworkCache<float> cache;
  std::vector<float> grad(value.parameter_count());
  EXPECT_LT(value.loss_gradient(phi.data(), windowed, cache, grad.data()), 1e-10);
  windowed.initial = {};  // from zero states instead
  EXPECT_GT(value.loss_gradient(phi.data(), windowed, cache, grad.data()), 1e-6);
}

TEST(ValueFunction, ARelativeDecreaseEndsTheFitEarly) {
  const ValueFunction value({Trunk::kMlp, 11, 16, 16, 1});
  const ValueBatch b = sequences(11, 50, 4, 5);
  std::vector<float> start(value.parameter_count());
  value.initialize(start, 1);
  ValueFitConfig config{40, 0.0};
  std::vector<float> phi = start;
  const int every_iteration = value.fit(phi, b, config).evaluations;
  config.relative_decrease = 0.05;
  phi = start;
  const ValueFitStats early = value.fit(phi, b, config);
  EXPECT_LT(early.evaluations, every_iteration / 2);
  EXPECT_LT(early.loss_after, early.loss_before);
}

}  // namespace
}  // namespace quadcrl::policy
