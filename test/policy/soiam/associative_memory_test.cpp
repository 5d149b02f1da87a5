// SOIAM recall: stored pairs come back exactly, recall under key noise degrades gracefully,
// and the memory file round-trips and refuses damage and content no learning makes.
#include "policy/soiam/associative_memory.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "policy/io/binary_io.hpp"
#include "policy/soiam/memory_file.hpp"

namespace quadcrl::policy::soiam {
namespace {

// A smooth key → value map: keys are 3 successive position errors (m), values the 3
// matching commands (a saturated P-D law), in different units and scales.
void pair_of(float e0, float e1, float e2, float out[3]) {
  for (int k = 0; k < 3; ++k) {
    const float e = k == 0 ? e0 : k == 1 ? e1 : e2;
    const float de = k == 0 ? e1 - e0 : e2 - e1;
    out[k] = std::tanh(-0.8f * e - 2.0f * de);
  }
}

AssociativeMemory trained_memory(int pairs, std::uint64_t seed) {
  AssociativeMemory m({3, 3, 0.5, 0.2}, {.lambda = 4000, .age_max = 750, .eta = 1});
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> e(-2.0f, 2.0f), step(-0.05f, 0.05f);
  for (int n = 0; n < pairs; ++n) {
    const float e0 = e(rng), e1 = e0 + step(rng), e2 = e1 + step(rng);
    const float key[3] = {e0, e1, e2};
    float value[3];
    pair_of(e0, e1, e2, value);
    m.learn(key, value);
  }
  return m;
}

TEST(AssociativeMemory, RecallsStoredPairsExactly) {
  AssociativeMemory m({3, 3, 1.0, 1.0}, {.lambda = 4000, .age_max = 750, .eta = 1});
  const float keys[3][3] = {{0, 0, 0}, {5, 5, 5}, {-5, 0, 5}};
  const float values[3][3] = {{0.1f, 0.2f, 0.3f}, {-1, -1, -1}, {0.5f, 0, -0.5f}};
  for (int k = 0; k < 3; ++k) m.learn(keys[k], values[k]);
  ASSERT_EQ(m.network().size(), 3);
  for (int k = 0; k < 3; ++k) {
    float out[3];
    ASSERT_TRUE(m.recall(keys[k], out));
    for (int i = 0; i < 3; ++i) EXPECT_FLOAT_EQ(out[i], values[k][i]);
  }
}

TEST(AssociativeMemory, RecallDegradesGracefullyUnderKeyNoise) {
  const AssociativeMemory m = trained_memory(20'000, 3);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> e(-1.8f, 1.8f), step(-0.05f, 0.05f);
  std::printf("SOIAM, %d nodes: key noise σ (m) → mean |recalled − true command| (k = 1, k = 4)\n", m.network().size());
  for (const double sigma : {0.0, 0.02, 0.05, 0.1, 0.2}) {
    std::normal_distribution<float> noise(0.0f, static_cast<float>(sigma));
    double error1 = 0, error4 = 0;
    const int trials = 2000;
    for (int t = 0; t < trials; ++t) {
      const float e0 = e(rng), e1 = e0 + step(rng), e2 = e1 + step(rng);
      float truth[3], out1[3], out4[3];
      pair_of(e0, e1, e2, truth);
      const float noisy[3] = {e0 + noise(rng), e1 + noise(rng), e2 + noise(rng)};
      m.recall(noisy, out1, 1);
      m.recall(noisy, out4, 4);
      error1 += std::abs(out1[2] - truth[2]) / trials;
      error4 += std::abs(out4[2] - truth[2]) / trials;
    }
    std::printf("  %.2f → %.4f, %.4f\n", sigma, error1, error4);
    // Graceful: the node quantisation error plus at most a linear growth with the noise (the
    // map itself changes by up to 0.8 + 2·2 per m of key error, about half that on average).
    EXPECT_LT(error1, 0.08 + 1.5 * sigma);
    EXPECT_LT(error4, 0.08 + 1.5 * sigma);
  }
}

TEST(AssociativeMemory, RefusesBadInput) {
  AssociativeMemory m({2, 1, 1.0, 1.0}, {});
  const float key[2] = {0, NAN}, value[1] = {0};
  EXPECT_THROW(m.learn(key, value), std::invalid_argument);
  const float short_key[1] = {0};
  EXPECT_THROW(m.learn(short_key, value), std::invalid_argument);
  float out[1];
  const float good[2] = {0, 0};
  EXPECT_FALSE(m.recall(good, out));  // empty
  EXPECT_THROW(AssociativeMemory({0, 1, 1, 1}, {}), std::invalid_argument);
  EXPECT_THROW(AssociativeMemory({1, 1, 0, 1}, {}), std::invalid_argument);
  EXPECT_THROW(AssociativeMemory({1, 1, 1, 1}, {.lambda = 10, .age_max = 0, .eta = 1}), std::invalid_argument);
}

TEST(MemoryFile, RoundTripsEveryNodeAndEdge) {
  NamedMemories pool;
  pool.emplace_back("xy", trained_memory(3000, 1));
  pool.emplace_back("z", trained_memory(500, 2));
  const auto path = std::filesystem::temp_directory_path() / ("quadcrl_soiam_" + std::to_string(::getpid()) + ".mem");
  save_memory_file(path, pool);
  const NamedMemories back = load_memory_file(path).memories;
  std::filesystem::remove(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(serialize_memories(back), serialize_memories(pool));
  EXPECT_EQ(back[0].first, "xy");
  EXPECT_EQ(back[0].second.network().size(), pool[0].second.network().size());
  EXPECT_EQ(back[0].second.network().edge_count(), pool[0].second.network().edge_count());
  EXPECT_EQ(back[1].second.network().inputs_seen(), 500);
}

TEST(MemoryFile, DamageIsRefusedClearly) {
  NamedMemories pool;
  pool.emplace_back("xy", trained_memory(300, 1));
  const std::string bytes = serialize_memories(pool);
  for (std::size_t at : {std::size_t{0}, std::size_t{9}, bytes.size() / 2, bytes.size() - 1}) {
    std::string damaged = bytes;
    damaged[at] = static_cast<char>(damaged[at] ^ 0x10);
    EXPECT_THROW(parse_memories(damaged), std::runtime_error) << at;
  }
  EXPECT_THROW(parse_memories(bytes.substr(0, bytes.size() / 3)), std::runtime_error);
  try {
    load_memory_file("/nonexistent/soiam.mem");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/soiam.mem"), std::string::npos);
  }
}

// A memory file's bytes with `edit` applied and the CRC made right again: what a hostile or
// buggy writer could hand over, with nothing but the content to catch it.
std::string edited_with_valid_crc(std::string bytes, const std::function<void(std::string&)>& edit) {
  bytes.resize(bytes.size() - sizeof(std::uint32_t));
  edit(bytes);
  const std::uint32_t crc = crc32(bytes.data(), bytes.size());
  bytes.append(reinterpret_cast<const char*>(&crc), sizeof crc);
  return bytes;
}

template <class T>
std::string bytes_of(T value) {
  return std::string(reinterpret_cast<const char*>(&value), sizeof value);
}

// Node 0's weights and wins stand in the file as written; a NaN, ∞ or huge weight or a win
// count below 1 — which no learning makes, and which would leave no node the nearest and
// crash the next learn — is refused as inconsistent, as an edge given twice is.
TEST(MemoryFile, RefusesWhatNoLearningMakes) {
  NamedMemories pool;
  pool.emplace_back("xy", trained_memory(300, 1));
  const Soinn& net = pool[0].second.network();
  const std::string bytes = serialize_memories(pool);
  const std::size_t weight_at = bytes.find(bytes_of(net.weight(0, 0)));
  const std::size_t wins_at = bytes.find(bytes_of(net.wins(0)), weight_at);
  ASSERT_NE(weight_at, std::string::npos);
  ASSERT_EQ(wins_at, weight_at + net.dimension() * sizeof(float));  // the node as put_memory writes it
  const auto replaced = [&](std::size_t at, const std::string& value) {
    return edited_with_valid_crc(bytes, [&](std::string& b) { b.replace(at, value.size(), value); });
  };
  EXPECT_NO_THROW(parse_memories(replaced(weight_at, bytes_of(net.weight(0, 0)))));  // the edit alone is harmless
  for (const float weight : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(), 1e30f})
    EXPECT_THROW(parse_memories(replaced(weight_at, bytes_of(weight))), std::runtime_error) << weight;
  for (const double wins : {0.0, -3.0, std::numeric_limits<double>::quiet_NaN()})
    EXPECT_THROW(parse_memories(replaced(wins_at, bytes_of(wins))), std::runtime_error) << wins;
  // The last edge once more: the edge count stands before the edges, 12 bytes each.
  const auto edges = static_cast<std::int64_t>(net.edge_count());
  ASSERT_GT(edges, 0);
  const std::string twice = edited_with_valid_crc(bytes, [&](std::string& b) {
    const std::size_t count_at = b.size() - static_cast<std::size_t>(edges) * 12 - sizeof(std::int64_t);
    b.replace(count_at, sizeof(std::int64_t), bytes_of(edges + 1));
    b += b.substr(b.size() - 12);
  });
  try {
    parse_memories(twice);
    FAIL() << "an edge given twice was loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("an edge given twice"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace quadcrl::policy::soiam
