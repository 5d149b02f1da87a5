// Network derivatives against central finite differences, in double precision.
#include "policy/networks/network.hpp"

#include <random>

#include <gtest/gtest.h>

namespace quadcrl::policy {
namespace {

struct Problem {
  NetworkSpec spec;
  int steps, batch;
  Matrix<double> input;
  std::vector<double> continues;
  Matrix<double> weights;  // L = Σ weights ⊙ output
  Vector<double> params;
  RecurrentState<double> initial;
};

Problem make_problem(Trunk trunk, int steps, int batch, std::uint64_t seed) {
  Problem p;
  p.spec = {trunk, 3, 5, 4, 2};
  p.steps = steps;
  p.batch = batch;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  const int n = steps * batch;
  p.input = Matrix<double>::NullaryExpr(3, n, [&] { return normal(rng); });
  p.weights = Matrix<double>::NullaryExpr(2, n, [&] { return normal(rng); });
  p.continues.assign(n, 1.0);
  for (int t = 0; t < steps; ++t)
    for (int b = 0; b < batch; ++b)
      if (t == 0 || (t + 3 * b) % 9 == 0) p.continues[t * batch + b] = 0.0;  // episode starts, mid-sequence too
  Network<double> net(p.spec);
  p.params.resize(net.parameter_count());
  net.initialize({p.params.data(), static_cast<std::size_t>(p.params.size())}, seed, 1.0);
  p.params += 0.1 * Vector<double>::NullaryExpr(p.params.size(), [&] { return normal(rng); });  // non-zero biases
  p.initial.h = Matrix<double>::NullaryExpr(4, batch, [&] { return 0.5 * normal(rng); });
  p.initial.c = Matrix<double>::NullaryExpr(4, batch, [&] { return 0.5 * normal(rng); });
  return p;
}

double loss(const Network<double>& net, const Problem& p, const Vector<double>& params) {
  NetworkCache<double> cache;
  net.forward(params.data(), p.input, p.steps, p.batch, p.continues, &p.initial, cache);
  return (cache.output.array() * p.weights.array()).sum();
}

Vector<double> random_direction(Eigen::Index n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  return Vector<double>::NullaryExpr(n, [&] { return normal(rng); });
}

// J v at the problem's point; leaves the forward pass in `cache`.
Matrix<double> jvp_at(const Network<double>& net, const Problem& p, const Vector<double>& v, NetworkCache<double>& cache) {
  net.forward(p.params.data(), p.input, p.steps, p.batch, p.continues, &p.initial, cache);
  Matrix<double> jv;
  net.jvp(p.params.data(), cache, v.data(), jv);
  return jv;
}

class NetworkDerivatives : public ::testing::TestWithParam<Trunk> {};

TEST_P(NetworkDerivatives, BackwardMatchesFiniteDifferencesThroughTwentyFourSteps) {
  const Problem p = make_problem(GetParam(), 24, 3, 11);
  Network<double> net(p.spec);
  NetworkCache<double> cache;
  net.forward(p.params.data(), p.input, p.steps, p.batch, p.continues, &p.initial, cache);
  Vector<double> grad = Vector<double>::Zero(net.parameter_count());
  net.backward(p.params.data(), cache, p.weights, grad.data());
  const double eps = 1e-6;
  double worst = 0.0;
  for (Eigen::Index k = 0; k < p.params.size(); ++k) {
    Vector<double> plus = p.params, minus = p.params;
    plus[k] += eps;
    minus[k] -= eps;
    const double fd = (loss(net, p, plus) - loss(net, p, minus)) / (2 * eps);
    worst = std::max(worst, std::abs(fd - grad[k]) / std::max(1.0, std::abs(fd)));
  }
  EXPECT_LT(worst, 1e-7);
}

TEST_P(NetworkDerivatives, JvpMatchesFiniteDifferences) {
  const Problem p = make_problem(GetParam(), 20, 2, 12);
  Network<double> net(p.spec);
  const Vector<double> v = random_direction(net.parameter_count(), 5);
  NetworkCache<double> cache;
  const Matrix<double> jv = jvp_at(net, p, v, cache);

  const double eps = 1e-6;
  NetworkCache<double> plus, minus;
  const Vector<double> pp = p.params + eps * v, pm = p.params - eps * v;
  net.forward(pp.data(), p.input, p.steps, p.batch, p.continues, &p.initial, plus);
  net.forward(pm.data(), p.input, p.steps, p.batch, p.continues, &p.initial, minus);
  const Matrix<double> fd = (plus.output - minus.output) / (2 * eps);
  EXPECT_LT((fd - jv).cwiseAbs().maxCoeff(), 1e-7 * std::max(1.0, fd.cwiseAbs().maxCoeff()));
}

TEST_P(NetworkDerivatives, JvpAndBackwardAreAdjoint) {
  // uᵀ (J v) = (Jᵀ u)ᵀ v for random u, v: the two modes describe the same Jacobian.
  const Problem p = make_problem(GetParam(), 30, 4, 13);
  Network<double> net(p.spec);
  const Vector<double> v = random_direction(net.parameter_count(), 6);
  NetworkCache<double> cache;
  const Matrix<double> jv = jvp_at(net, p, v, cache);
  Vector<double> jtu = Vector<double>::Zero(net.parameter_count());
  net.backward(p.params.data(), cache, p.weights, jtu.data());
  EXPECT_NEAR((p.weights.array() * jv.array()).sum(), jtu.dot(v), 1e-9 * std::abs(jtu.dot(v)));
}

INSTANTIATE_TEST_SUITE_P(Trunks, NetworkDerivatives, ::testing::Values(Trunk::kLstm, Trunk::kMlp),
                         [](const auto& info) { return trunk_name(info.param); });

TEST(Lstm, EpisodeStartResetsTheState) {
  // Two sequences with the same inputs from the reset on; different histories before it.
  Problem p = make_problem(Trunk::kLstm, 10, 2, 14);
  for (int t = 0; t < 10; ++t) p.continues[t * 2] = p.continues[t * 2 + 1] = (t == 0 || t == 4) ? 0.0 : 1.0;
  for (int t = 4; t < 10; ++t) p.input.col(t * 2 + 1) = p.input.col(t * 2);
  Network<double> net(p.spec);
  NetworkCache<double> cache;
  net.forward(p.params.data(), p.input, p.steps, p.batch, p.continues, nullptr, cache);
  EXPECT_NE(cache.output.col(3 * 2), cache.output.col(3 * 2 + 1));
  for (int t = 4; t < 10; ++t) EXPECT_EQ(cache.output.col(t * 2), cache.output.col(t * 2 + 1)) << t;
}

// Truncation every 4 steps cuts the gradient at steps 4 and 8: what reaches the parameters
// from a loss on steps 8..11 is exactly the gradient of those four steps run alone from the
// state the full run entered step 8 with (a constant there). And it is not the whole gradient.
TEST(Lstm, TruncatedBackpropagationIsTheGradientOfTheLastWindowAlone) {
  constexpr int kSteps = 12, kTruncation = 4, kFrom = 8;
  Problem p = make_problem(Trunk::kLstm, kSteps, 1, 15);
  std::fill(p.continues.begin(), p.continues.end(), 1.0);
  p.weights.leftCols(kFrom).setZero();  // a loss on the last window only
  Network<double> net(p.spec);
  NetworkCache<double> cache;
  net.forward(p.params.data(), p.input, p.steps, p.batch, p.continues, nullptr, cache);
  Vector<double> full = Vector<double>::Zero(net.parameter_count()), truncated = full;
  net.backward(p.params.data(), cache, p.weights, full.data());
  net.backward(p.params.data(), cache, p.weights, truncated.data(), kTruncation);

  const RecurrentState<double> entering{cache.previous_h.col(kFrom), cache.previous_c.col(kFrom)};
  const Matrix<double> window_input = p.input.rightCols(kSteps - kFrom), window_weights = p.weights.rightCols(kSteps - kFrom);
  const std::vector<double> window_continues(kSteps - kFrom, 1.0);
  NetworkCache<double> window;
  net.forward(p.params.data(), window_input, kSteps - kFrom, 1, window_continues, &entering, window);
  Vector<double> alone = Vector<double>::Zero(net.parameter_count());
  net.backward(p.params.data(), window, window_weights, alone.data());

  EXPECT_LT((truncated - alone).cwiseAbs().maxCoeff(), 1e-12 * std::max(1.0, alone.cwiseAbs().maxCoeff()));
  EXPECT_GT((full - truncated).norm(), 1e-6 * full.norm());
}

TEST(NetworkSpec, RejectsAbsurdSizes) {
  EXPECT_THROW(Network<float>(NetworkSpec{Trunk::kLstm, 0, 128, 128, 2}), std::invalid_argument);
  EXPECT_THROW(Network<float>(NetworkSpec{Trunk::kMlp, 8, 1 << 20, 64, 2}), std::invalid_argument);
  EXPECT_THROW(parse_trunk("gru"), std::invalid_argument);
}

TEST(Network, FloatAgreesWithDouble) {
  const Problem p = make_problem(Trunk::kLstm, 16, 3, 16);
  Network<double> nd(p.spec);
  Network<float> nf(p.spec);
  NetworkCache<double> cd;
  NetworkCache<float> cf;
  nd.forward(p.params.data(), p.input, p.steps, p.batch, p.continues, nullptr, cd);
  const Vector<float> pf = p.params.cast<float>();
  const std::vector<float> continues(p.continues.begin(), p.continues.end());
  nf.forward(pf.data(), p.input.cast<float>(), p.steps, p.batch, continues, nullptr, cf);
  EXPECT_LT((cf.output.cast<double>() - cd.output).cwiseAbs().maxCoeff(), 1e-5);
}

}  // namespace
}  // namespace quadcrl::policy
