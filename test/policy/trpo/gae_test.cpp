#include "policy/trpo/gae.hpp"

#include <random>

#include <gtest/gtest.h>

namespace quadcrl::policy {
namespace {

// The definition, summed directly: A_t = Σ_{k≥0} (γλ)^k δ_{t+k} up to the episode's end.
struct Reference {
  std::vector<double> advantages, returns;
};

Reference direct(const std::vector<double>& r, const std::vector<double>& v, const std::vector<double>& boot,
                 const std::vector<StepEnd>& ends, double gamma, double lambda) {
  const std::size_t n = r.size();
  Reference out{std::vector<double>(n), std::vector<double>(n)};
  for (std::size_t t = 0; t < n; ++t) {
    double a = 0, ret = 0, discount = 1;
    for (std::size_t k = t; k < n; ++k) {
      const double next = ends[k] == StepEnd::kNone ? v[k + 1] : ends[k] == StepEnd::kTruncated ? boot[k] : 0.0;
      const double delta = r[k] + gamma * next - v[k];
      a += std::pow(gamma * lambda, static_cast<double>(k - t)) * delta;
      ret += discount * r[k];
      discount *= gamma;
      if (ends[k] != StepEnd::kNone) {
        if (ends[k] == StepEnd::kTruncated) ret += discount * boot[k];
        break;
      }
    }
    out.advantages[t] = a;
    out.returns[t] = ret;
  }
  return out;
}

TEST(Gae, MatchesTheDirectSumWithBothEpisodeEndings) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal;
  const std::size_t n = 300;
  std::vector<double> r(n), v(n), boot(n);
  std::vector<StepEnd> ends(n, StepEnd::kNone);
  for (std::size_t k = 0; k < n; ++k) {
    r[k] = normal(rng);
    v[k] = normal(rng);
    boot[k] = 10.0 * normal(rng);  // large, so a wrong bootstrap shows
    if (k % 37 == 36) ends[k] = StepEnd::kTerminated;
    if (k % 53 == 52) ends[k] = StepEnd::kTruncated;
  }
  ends[n - 1] = StepEnd::kTruncated;
  const GaeConfig config{0.99, 0.95};
  std::vector<double> a(n), ret(n);
  generalized_advantages(r, v, boot, ends, config, a, ret);
  const Reference ref = direct(r, v, boot, ends, config.gamma, config.lambda);
  for (std::size_t k = 0; k < n; ++k) {
    EXPECT_NEAR(a[k], ref.advantages[k], 1e-10) << k;
    EXPECT_NEAR(ret[k], ref.returns[k], 1e-10) << k;
  }
}

TEST(Gae, TerminationDoesNotBootstrapButTruncationDoes) {
  const std::vector<double> r{1.0}, v{0.5}, boot{100.0};
  std::vector<double> a(1), ret(1);
  generalized_advantages(r, v, boot, std::vector<StepEnd>{StepEnd::kTerminated}, {0.9, 1.0}, a, ret);
  EXPECT_DOUBLE_EQ(a[0], 0.5);
  EXPECT_DOUBLE_EQ(ret[0], 1.0);
  generalized_advantages(r, v, boot, std::vector<StepEnd>{StepEnd::kTruncated}, {0.9, 1.0}, a, ret);
  EXPECT_DOUBLE_EQ(a[0], 1.0 + 90.0 - 0.5);
  EXPECT_DOUBLE_EQ(ret[0], 91.0);
}

TEST(Gae, RefusesAnUnfinishedEpisode) {
  const std::vector<double> x{1.0, 2.0};
  std::vector<double> a(2), ret(2);
  EXPECT_THROW(generalized_advantages(x, x, x, std::vector<StepEnd>{StepEnd::kNone, StepEnd::kNone}, {}, a, ret),
               std::invalid_argument);
}

TEST(NormalizeWeighted, IgnoresZeroWeightSamplesInTheStatistics) {
  std::vector<float> v{1.0f, 3.0f, 1000.0f};
  const std::vector<float> w{1.0f, 1.0f, 0.0f};
  normalize_weighted(v, w);
  EXPECT_NEAR(v[0], -1.0f, 1e-5f);
  EXPECT_NEAR(v[1], 1.0f, 1e-5f);
}

}  // namespace
}  // namespace quadcrl::policy
