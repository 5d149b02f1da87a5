// SOIAM speed on one core (targets of the SOIAM issue: recall ≤ 5 µs at 4,000 nodes,
// learning ≥ 100,000 inputs/s at 500 nodes): one memory of a joint XY network's shape (a
// key of 3 × 2 positions, a value of 3 × 2 commands: the larger of the shapes), and the
// whole data pool's recall (three axis memories of 3 + 3 floats per node) as flight uses it.
//   build/release/test/bench/bench_soiam --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <cmath>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>

#include "policy/soiam/associative_memory.hpp"
#include "policy/soiam/data_pool.hpp"

namespace {

using quadcrl::policy::soiam::AssociativeMemory;

constexpr int kKey = 6, kValue = 6;

// A memory of exactly `nodes` nodes spread over the key space (recall cost depends on the
// node count only).
AssociativeMemory memory_of(int nodes) {
  AssociativeMemory m({kKey, kValue, 0.5, 0.2}, {});
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> w(kKey + kValue);
  for (int n = 0; n < nodes; ++n) {
    for (float& x : w) x = u(rng);
    m.network().add_node(w, 1.0);
  }
  return m;
}

void BM_SoiamRecall(benchmark::State& state) {
  const AssociativeMemory m = memory_of(static_cast<int>(state.range(0)));
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<float> u(-0.5f, 0.5f);
  float key[kKey], value[kValue];
  for (auto _ : state) {
    for (float& k : key) k = u(rng);
    m.recall(key, value, static_cast<int>(state.range(1)));
    benchmark::DoNotOptimize(value);
  }
}
BENCHMARK(BM_SoiamRecall)->Args({500, 1})->Args({4000, 1})->Args({4000, 4})->Unit(benchmark::kMicrosecond);

// The command for one window from a pool whose six memories hold `nodes` nodes each.
void BM_DataPoolRecall(benchmark::State& state) {
  using namespace quadcrl::policy::soiam;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  NamedMemories memories;
  for (const char* name : {"x", "y", "z", "x_fine", "y_fine", "z_fine"}) {
    AssociativeMemory m({kWindow, kWindow, 0.5, 0.2}, {});
    std::vector<float> w(2 * kWindow);
    for (int n = 0; n < state.range(0); ++n) {
      for (float& x : w) x = u(rng);
      m.network().add_node(w, 1.0);
    }
    memories.emplace_back(name, std::move(m));
  }
  const DataPool pool({}, SavedPool{PoolOptions::thesis(), std::move(memories)});  // 3-D keys: the thesis's pool
  Window window;
  Recalled out;
  for (auto _ : state) {
    const float ex = u(rng), ey = u(rng), ez = u(rng);
    for (int t = 0; t < kWindow; ++t) window[t] = {ex + 0.01f * t, ey - 0.01f * t, ez, 0, 0, 0};
    pool.recall(window, out);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_DataPoolRecall)->Arg(4000)->Unit(benchmark::kMicrosecond);

// Learning at about `nodes` nodes: grown from a demonstration-like stream (windows of a
// slowly moving 2-D error, commands a smooth function of them), then fed inputs near existing
// nodes, as a trained memory sees familiar data (some still become nodes: an input on top of
// s1 can be farther from s2 than s2's own neighbourhood).
void BM_SoiamLearn(benchmark::State& state) {
  AssociativeMemory m({kKey, kValue, 0.5, 0.2}, {.lambda = 4000, .age_max = 750, .eta = 1});
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f), step(-0.05f, 0.05f);
  float key[kKey], value[kValue];
  while (m.network().size() < state.range(0)) {
    const float ex = u(rng), ey = u(rng), vx = step(rng), vy = step(rng);
    for (int t = 0; t < 3; ++t) {
      key[2 * t] = ex + t * vx;
      key[2 * t + 1] = ey + t * vy;
    }
    for (int i = 0; i < kValue; ++i) value[i] = std::tanh(-0.8f * key[i] - 2.0f * (i % 2 ? vy : vx));
    m.learn(key, value);
  }
  std::normal_distribution<float> jitter(0.0f, 1e-3f);
  std::uniform_int_distribution<int> pick(0, m.network().size() - 1);
  for (auto _ : state) {
    const int node = pick(rng);
    for (int i = 0; i < kKey; ++i) key[i] = m.network().weight(node, i) * 0.5f + jitter(rng);
    for (int i = 0; i < kValue; ++i) value[i] = m.network().weight(node, kKey + i) * 0.2f + jitter(rng);
    m.learn(key, value);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["nodes"] = m.network().size();
}
// A fixed number of inputs, so that the network stays near its starting size (counter "nodes":
// the size at the end).
BENCHMARK(BM_SoiamLearn)->Arg(500)->Arg(4000)->Iterations(20000)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
