// SOINN's rules one at a time, then its purpose: on two Gaussian blobs and a ring in 10 %
// uniform noise it finds exactly three clusters.
#include "policy/soiam/soinn.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <random>
#include <type_traits>

#include <gtest/gtest.h>

namespace quadcrl::policy::soiam {
namespace {

// SoinnConfig is built by name only: SoinnConfig{4000, 750, 1} (λ, age as the reference
// orders them) must not compile, nor must any other positional form.
template <class... Values>
concept PositionallyBuildable = requires(Values... v) {
  SoinnConfig{v...};
};
static_assert(!PositionallyBuildable<int, int, int> && !PositionallyBuildable<int>);
static_assert(!std::is_constructible_v<SoinnConfig, int, int, int>);  // C++20 SoinnConfig(4000, 750, 1)
static_assert(SoinnConfig{.lambda = 4000, .age_max = 750}.eta == 1);

void learn(Soinn& s, float x, float y) {
  const float v[2] = {x, y};
  s.learn(v);
}

TEST(Soinn, FirstTwoInputsBecomeNodesAndAFarInputANewNode) {
  Soinn s(2, {.lambda = 1000, .age_max = 100, .eta = 1});
  learn(s, 0, 0);
  learn(s, 1, 0);
  EXPECT_EQ(s.size(), 2);
  EXPECT_EQ(s.edge_count(), 0);
  // Lone nodes' thresholds are their distance to the nearest other node (1 here): an input
  // at distance 3 from both is new.
  learn(s, 0, 3);
  EXPECT_EQ(s.size(), 3);
}

TEST(Soinn, ANearInputConnectsTheWinnersAndMovesThem) {
  Soinn s(2, {.lambda = 1000, .age_max = 100, .eta = 1});
  learn(s, 0, 0);
  learn(s, 1, 0);
  learn(s, 0.2f, 0);  // s1 = node 0 (0.2 < T = 1), s2 = node 1 (0.8 < T = 1)
  ASSERT_EQ(s.size(), 2);
  ASSERT_EQ(s.edge_count(), 1);
  EXPECT_EQ(s.neighbours(0)[0].node, 1);
  EXPECT_EQ(s.neighbours(0)[0].age, 1);  // created at 0, then s1's edges aged by 1
  EXPECT_DOUBLE_EQ(s.wins(0), 2.0);
  EXPECT_FLOAT_EQ(s.weight(0, 0), 0.1f);                  // W += (x − W) / M, M = 2
  EXPECT_FLOAT_EQ(s.weight(1, 0), 1.0f - 0.8f / 200.0f);  // neighbour: (x − W) / (100 M)
}

TEST(Soinn, ThresholdOfAConnectedNodeIsItsFarthestNeighbour) {
  Soinn s(2, {.lambda = 1000, .age_max = 100, .eta = 1});
  learn(s, 0, 0);
  learn(s, 1, 0);
  learn(s, 0.5f, 0);  // connects 0 and 1
  // Node 0 (now near 0.0025) has neighbour 1 at ≈ 0.99: an input 1.5 from node 0 and 0.5 from
  // node 1 exceeds node 0's threshold and becomes a node.
  learn(s, 1.5f, 0);
  EXPECT_EQ(s.size(), 3);
}

void learn1(Soinn& s, float v) {
  const float x[1] = {v};
  s.learn(x);
}

TEST(Soinn, EdgesPastAgeMaxAreRemovedWithTheNodesTheyLeaveAlone) {
  Soinn s(1, {.lambda = 1000, .age_max = 2, .eta = 0});
  for (float v : {0.0f, 1.0f, 0.4f}) learn1(s, v);  // nodes at 0 and 1, edge 0–1 of age 1
  learn1(s, -1.0f);                                 // beyond node 0's threshold: node 2
  ASSERT_EQ(s.size(), 3);
  learn1(s, -0.3f);  // s1 = node 0, s2 = node 2: edge 0–2 new, edge 0–1 ages to 2
  ASSERT_EQ(s.edge_count(), 2);
  for (const Edge& e : s.neighbours(0)) EXPECT_EQ(e.age, e.node == 1 ? 2 : 1);
  learn1(s, -0.3f);  // edge 0–1 ages to 3 > age_max: removed, and node 1, left alone, too
  EXPECT_EQ(s.size(), 2);
  EXPECT_EQ(s.edge_count(), 1);
  EXPECT_LT(s.weight(1, 0), -0.9f);  // the survivor is the node near −1
}

TEST(Soinn, EveryLambdaInputsSparseNodesAreDeletedWithoutCascade) {
  Soinn lone(1, {.lambda = 6, .age_max = 100, .eta = 1});
  for (float v : {0.0f, 1.0f, 0.5f, 10.0f, 20.0f}) learn1(lone, v);  // nodes 0, 1 (edge); 10 and 20 alone
  ASSERT_EQ(lone.size(), 4);
  learn1(lone, 0.6f);  // the 6th input: the sweep removes the two lone nodes
  EXPECT_EQ(lone.size(), 2);
  EXPECT_EQ(lone.edge_count(), 1);

  // A chain a–b–c with eta = 2: a and c (one neighbour) go; b, left with none, stays.
  Soinn chain(1, {.lambda = 1, .age_max = 100, .eta = 2});
  for (float v : {0.0f, 1.0f, 2.0f}) {
    const float w[1] = {v};
    chain.add_node(w, 1.0);
  }
  chain.add_edge(0, 1, 0);
  chain.add_edge(1, 2, 0);
  learn1(chain, 100.0f);  // a far input: a new lone node, then the sweep (λ = 1)
  ASSERT_EQ(chain.size(), 1);
  EXPECT_FLOAT_EQ(chain.weight(0, 0), 1.0f);
}

// Components with at least 3 nodes after learning the data set drawn with `seed`.
int large_clusters(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> normal(0.0f, 0.08f);
  std::uniform_real_distribution<float> uniform(0.0f, 1.0f);
  Soinn s(2, {.lambda = 100, .age_max = 100, .eta = 2});
  for (int n = 0; n < 30'000; ++n) {
    float x = 0, y = 0;
    const float pick = uniform(rng);
    if (pick < 0.1f) {  // 10 % uniform noise over the 10 × 10 square
      x = 10 * uniform(rng) - 1.5f;
      y = 10 * uniform(rng) - 1.5f;
    } else if (pick < 0.4f) {
      x = normal(rng);
      y = normal(rng);
    } else if (pick < 0.7f) {
      x = 7 + normal(rng);
      y = normal(rng);
    } else {  // a ring of radius 1.2 around (3.5, 6)
      const float a = 2 * std::numbers::pi_v<float> * uniform(rng);
      x = 3.5f + 1.2f * std::cos(a) + 0.5f * normal(rng);
      y = 6.0f + 1.2f * std::sin(a) + 0.5f * normal(rng);
    }
    learn(s, x, y);
  }
  const int count = s.cluster_count();
  const std::vector<int> label = s.cluster_labels();
  std::vector<int> members(count, 0);
  for (int l : label) ++members[l];
  int big = 0;
  for (int m : members) big += m >= 3;
  std::printf("SOINN, seed %llu: %d nodes, %lld edges, %d components, %d of them with >= 3 nodes\n",
              static_cast<unsigned long long>(seed), s.size(), static_cast<long long>(s.edge_count()), count, big);
  return big;
}

TEST(Soinn, FindsTwoBlobsAndARingInNoise) {
  for (std::uint64_t seed = 1; seed <= 5; ++seed) EXPECT_EQ(large_clusters(seed), 3) << "seed " << seed;
}

// What a loaded network may hold: finite weights within ±10^6, wins of at least 1,
// non-negative ages, at most 10^4 edges at a node (so a learn next to one stays cheap).
TEST(Soinn, LoadingRefusesNodesAndEdgesNoLearningMakes) {
  Soinn s(2, {.lambda = 100, .age_max = 50});
  const float ok[2] = {0.5f, -0.5f};
  EXPECT_EQ(s.add_node(ok, 1.0), 0);
  for (const float bad : {std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::infinity(), 2e6f}) {
    const float w[2] = {0.0f, bad};
    EXPECT_THROW(s.add_node(w, 1.0), std::invalid_argument) << bad;
  }
  for (const double wins : {0.5, std::numeric_limits<double>::infinity()})
    EXPECT_THROW(s.add_node(ok, wins), std::invalid_argument);
  EXPECT_EQ(s.size(), 1);
  while (s.size() <= static_cast<int>(Soinn::kMaxLoadedEdgesPerNode) + 1) s.add_node(ok, 1.0);
  EXPECT_THROW(s.add_edge(0, 1, -1), std::invalid_argument);
  for (int n = 1; n <= static_cast<int>(Soinn::kMaxLoadedEdgesPerNode); ++n) s.add_edge(0, n, 3);
  EXPECT_EQ(s.neighbours(0).size(), Soinn::kMaxLoadedEdgesPerNode);
  EXPECT_THROW(s.add_edge(0, s.size() - 1, 3), std::invalid_argument);
  EXPECT_EQ(s.neighbours(5).front().age, 3);
}

}  // namespace
}  // namespace quadcrl::policy::soiam
