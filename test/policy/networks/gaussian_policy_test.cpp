// The policy's derivatives: surrogate and KL gradients against finite differences, and the
// exact Fisher-vector product against finite differences of ∇KL.
#include "policy/networks/gaussian_policy.hpp"

#include <numbers>
#include <random>

#include <gtest/gtest.h>

namespace quadcrl::policy {
namespace {

struct Batch {
  PolicySpec spec;
  int steps = 12, batch = 3;
  Matrix<double> obs, actions;
  std::vector<double> continues, advantages, weights, old_log_prob;
  Vector<double> theta;
};

Batch make_batch(SigmaHead head, Trunk trunk, std::uint64_t seed) {
  Batch b;
  b.spec = {trunk, 4, 2, 6, 5, head, 0.7, 1e-3};
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  const int n = b.steps * b.batch;
  b.obs = Matrix<double>::NullaryExpr(4, n, [&] { return normal(rng); });
  b.actions = Matrix<double>::NullaryExpr(2, n, [&] { return normal(rng); });
  for (int k = 0; k < n; ++k) {
    b.continues.push_back(k < b.batch || k % 7 == 0 ? 0.0 : 1.0);
    b.advantages.push_back(normal(rng));
    b.weights.push_back(k % 5 == 4 ? 0.0 : 1.0);  // some padding
    b.old_log_prob.push_back(-2.0 + 0.3 * normal(rng));
  }
  GaussianPolicy<double> policy(b.spec);
  b.theta.resize(policy.parameter_count());
  policy.initialize({b.theta.data(), static_cast<std::size_t>(b.theta.size())}, seed);
  b.theta += 0.2 * Vector<double>::NullaryExpr(b.theta.size(), [&] { return normal(rng); });
  return b;
}

double surrogate(const GaussianPolicy<double>& policy, const Batch& b, const Vector<double>& theta) {
  PolicyCache<double> c;
  policy.evaluate(theta.data(), b.obs, b.steps, b.batch, b.continues, nullptr, c);
  std::vector<double> lp(b.obs.cols());
  gaussian_log_prob<double>(c.mean, c.sigma, b.actions, lp);
  double num = 0, den = 0;
  for (std::size_t k = 0; k < lp.size(); ++k) {
    num += b.weights[k] * b.advantages[k] * std::exp(lp[k] - b.old_log_prob[k]);
    den += b.weights[k];
  }
  return num / den;
}

using Variant = std::tuple<SigmaHead, Trunk>;
class PolicyDerivatives : public ::testing::TestWithParam<Variant> {};

// The largest gap between `g` and the central differences (step 1e-6) of `f` at `theta`.
template <class F>
double worst_gradient_error(F f, const Vector<double>& theta, const Vector<double>& g) {
  double worst = 0;
  for (Eigen::Index k = 0; k < g.size(); ++k) {
    Vector<double> p = theta, m = theta;
    p[k] += 1e-6;
    m[k] -= 1e-6;
    worst = std::max(worst, std::abs((f(p) - f(m)) / 2e-6 - g[k]));
  }
  return worst;
}

TEST_P(PolicyDerivatives, SurrogateGradientMatchesFiniteDifferences) {
  const Batch b = make_batch(std::get<0>(GetParam()), std::get<1>(GetParam()), 21);
  GaussianPolicy<double> policy(b.spec);
  PolicyCache<double> c;
  policy.evaluate(b.theta.data(), b.obs, b.steps, b.batch, b.continues, nullptr, c);
  Vector<double> g = Vector<double>::Zero(policy.parameter_count());
  const double value = policy.surrogate_gradient(b.theta.data(), c, b.actions, b.advantages, b.weights, b.old_log_prob, g.data());
  EXPECT_NEAR(value, surrogate(policy, b, b.theta), 1e-12);
  const double worst = worst_gradient_error([&](const Vector<double>& t) { return surrogate(policy, b, t); }, b.theta, g);
  EXPECT_LT(worst, 1e-7 * std::max(1.0, g.cwiseAbs().maxCoeff()));
}

// Behaviour cloning's loss: Σ w·‖μ − a‖² / Σ w.
double mean_error(const GaussianPolicy<double>& policy, const Batch& b, const Vector<double>& theta) {
  PolicyCache<double> c;
  policy.evaluate(theta.data(), b.obs, b.steps, b.batch, b.continues, nullptr, c);
  double num = 0, den = 0;
  for (Eigen::Index k = 0; k < b.obs.cols(); ++k) {
    num += b.weights[k] * (c.mean.col(k) - b.actions.col(k)).squaredNorm();
    den += b.weights[k];
  }
  return num / den;
}

TEST_P(PolicyDerivatives, MeanErrorGradientMatchesFiniteDifferences) {
  const Batch b = make_batch(std::get<0>(GetParam()), std::get<1>(GetParam()), 23);
  GaussianPolicy<double> policy(b.spec);
  PolicyCache<double> c;
  policy.evaluate(b.theta.data(), b.obs, b.steps, b.batch, b.continues, nullptr, c);
  Vector<double> g = Vector<double>::Zero(policy.parameter_count());
  const double value = policy.mean_error_gradient(b.theta.data(), c, b.actions, b.weights, g.data());
  EXPECT_NEAR(value, mean_error(policy, b, b.theta), 1e-12);
  const double worst = worst_gradient_error([&](const Vector<double>& t) { return mean_error(policy, b, t); }, b.theta, g);
  EXPECT_LT(worst, 1e-7 * std::max(1.0, g.cwiseAbs().maxCoeff()));
  if (b.spec.sigma_head == SigmaHead::kStateIndependent) {  // σ is not cloned
    EXPECT_EQ(g.tail(b.spec.action_size).cwiseAbs().maxCoeff(), 0.0);
  }
}

TEST_P(PolicyDerivatives, FisherVectorProductIsTheHessianOfKl) {
  const Batch b = make_batch(std::get<0>(GetParam()), std::get<1>(GetParam()), 22);
  GaussianPolicy<double> policy(b.spec);
  PolicyCache<double> at_old;
  policy.evaluate(b.theta.data(), b.obs, b.steps, b.batch, b.continues, nullptr, at_old);
  const Matrix<double> old_mean = at_old.mean, old_sigma = at_old.sigma;

  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal;
  const Vector<double> v = Vector<double>::NullaryExpr(policy.parameter_count(), [&] { return normal(rng); });
  Vector<double> fv(policy.parameter_count());
  policy.fisher_vector_product(b.theta.data(), at_old, b.weights, v.data(), fv.data());

  auto kl_grad = [&](const Vector<double>& theta) {
    PolicyCache<double> c;
    policy.evaluate(theta.data(), b.obs, b.steps, b.batch, b.continues, nullptr, c);
    Vector<double> g = Vector<double>::Zero(policy.parameter_count());
    policy.kl_gradient(theta.data(), c, old_mean, old_sigma, b.weights, g.data());
    return g;
  };
  EXPECT_LT(kl_grad(b.theta).norm(), 1e-12);  // KL is minimal (zero) at the old policy
  const double eps = 1e-5;
  const Vector<double> fd = (kl_grad(b.theta + eps * v) - kl_grad(b.theta - eps * v)) / (2 * eps);
  EXPECT_LT((fd - fv).norm(), 1e-6 * fv.norm());
}

TEST_P(PolicyDerivatives, FisherIsSymmetricPositiveSemidefinite) {
  const Batch b = make_batch(std::get<0>(GetParam()), std::get<1>(GetParam()), 23);
  GaussianPolicy<double> policy(b.spec);
  PolicyCache<double> c;
  policy.evaluate(b.theta.data(), b.obs, b.steps, b.batch, b.continues, nullptr, c);
  std::mt19937_64 rng(4);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 5; ++trial) {
    const Vector<double> u = Vector<double>::NullaryExpr(policy.parameter_count(), [&] { return normal(rng); });
    const Vector<double> v = Vector<double>::NullaryExpr(policy.parameter_count(), [&] { return normal(rng); });
    Vector<double> fu(u.size()), fv(v.size());
    policy.fisher_vector_product(b.theta.data(), c, b.weights, u.data(), fu.data());
    policy.fisher_vector_product(b.theta.data(), c, b.weights, v.data(), fv.data());
    EXPECT_NEAR(u.dot(fv), v.dot(fu), 1e-10 * std::abs(u.dot(fv)));
    EXPECT_GE(v.dot(fv), 0.0);
  }
}

INSTANTIATE_TEST_SUITE_P(Heads, PolicyDerivatives,
                         ::testing::Values(Variant{SigmaHead::kSoftplus, Trunk::kLstm},
                                           Variant{SigmaHead::kStateIndependent, Trunk::kMlp},
                                           Variant{SigmaHead::kStateIndependent, Trunk::kLstm}),
                         [](const auto& info) {
                           return std::string(std::get<0>(info.param) == SigmaHead::kSoftplus ? "softplus" : "logstd") + "_" +
                                  trunk_name(std::get<1>(info.param));
                         });

TEST(Gaussian, LogProbAndKlMatchClosedForms) {
  Matrix<double> m0(1, 1), s0(1, 1), m1(1, 1), s1(1, 1), a(1, 1);
  m0 << 0.5;
  s0 << 0.8;
  m1 << -0.1;
  s1 << 1.3;
  a << 0.2;
  double lp, kl;
  gaussian_log_prob<double>(m0, s0, a, {&lp, 1});
  EXPECT_NEAR(lp, -0.5 * std::pow((0.2 - 0.5) / 0.8, 2) - std::log(0.8) - 0.5 * std::log(2 * std::numbers::pi), 1e-14);
  gaussian_kl<double>(m0, s0, m1, s1, {&kl, 1});
  EXPECT_NEAR(kl, std::log(1.3 / 0.8) + (0.64 + 0.36) / (2 * 1.69) - 0.5, 1e-14);
}

TEST(Policy, InitialSigmaAndSmallMean) {
  for (const PolicySpec& spec : {thesis_policy(8, 2), mlp_policy(8, 2)}) {
    GaussianPolicy<float> policy(spec);
    std::vector<float> theta(policy.parameter_count());
    policy.initialize(theta, 1);
    PolicyCache<float> c;
    const Matrix<float> obs = Matrix<float>::Random(8, 10);
    const std::vector<float> continues(10, 1.0f);
    policy.evaluate(theta.data(), obs, 10, 1, continues, nullptr, c);
    EXPECT_NEAR(c.sigma.mean(), 0.5f, 0.02f);
    EXPECT_LT(c.mean.cwiseAbs().maxCoeff(), 0.1f);
  }
}

}  // namespace
}  // namespace quadcrl::policy
