// Throughput of the MuJoCo tasks on one core, three layers measured in the same run on the
// same kind of episodes (the task's reset and termination, Gaussian actions of σ 1 as the
// initial policy's, clamped to the motors' range):
//   - raw: MuJoCo alone — mj_step for the control period's substeps, the environment's
//     reset when its episode ends — the floor;
//   - env: MujocoEnv::step (raw plus observation, reward, termination and NaN checks);
//   - rollout: RolloutCollector with 8 environments and the policy in the loop (MLP and the
//     thesis's LSTM), what a worker's rollout runs at.
// Every counter is control steps/s, so the three layers compare directly.
//   build/release/test/bench/bench_mujoco --benchmark_min_time=1 --benchmark_repetitions=3
//   --benchmark_report_aggregates_only=true
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <span>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <mujoco/mujoco.h>

#include "policy/networks/gaussian_policy.hpp"
#include "sim/env_factory.hpp"
#include "sim/mujoco/mujoco_env.hpp"
#include "workers/training/rollout.hpp"

namespace {

using namespace quadcrl;

const char* const kTasks[] = {"mujoco:inverted-pendulum", "mujoco:reacher", "mujoco:humanoid"};

void report_steps(benchmark::State& state, double steps) {
  state.counters["control_steps_per_s"] = benchmark::Counter(steps, benchmark::Counter::kIsRate);
}

// Actions drawn before timing (σ 1, clamped to the motors' range), replayed in a cycle.
class ActionTape {
 public:
  explicit ActionTape(const sim::EnvSpec& spec) : size_(spec.action_size), actions_(kSteps * spec.action_size) {
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (std::size_t i = 0; i < actions_.size(); ++i)
      actions_[i] = std::clamp(normal(rng), spec.action_low[i % size_], spec.action_high[i % size_]);
  }
  std::span<const double> next() {
    const std::span<const double> a(actions_.data() + static_cast<std::size_t>(at_) * size_, size_);
    at_ = (at_ + 1) % kSteps;
    return a;
  }

 private:
  static constexpr int kSteps = 4096;
  std::size_t size_;
  std::vector<double> actions_;
  int at_ = 0;
};

void BM_MujocoRaw(benchmark::State& state) {
  const std::string task = kTasks[state.range(0)];
  sim::MujocoEnv env({sim::parse_mujoco_task(task), {}, 0});
  const mjModel* m = env.model();
  mjData* d = env.data();
  const int substeps = static_cast<int>(std::lround(env.spec().control_period_s / m->opt.timestep));
  const std::int64_t limit = env.spec().max_episode_steps;
  std::vector<double> obs(env.spec().observation_size);
  ActionTape tape(env.spec());
  std::uint64_t episode = 1;
  std::int64_t elapsed = 0;
  env.reset(episode, obs);
  for (auto _ : state) {
    const std::span<const double> action = tape.next();
    for (int i = 0; i < m->nu; ++i) d->ctrl[i] = action[i];
    for (int k = 0; k < substeps; ++k) mj_step(m, d);
    if (env.is_terminal() || ++elapsed >= limit) {
      env.reset(++episode, obs);
      elapsed = 0;
    }
  }
  benchmark::DoNotOptimize(d->qpos[0]);
  state.SetLabel(task + ", " + std::to_string(substeps) + " mj_step per control step");
  report_steps(state, static_cast<double>(state.iterations()));
}
BENCHMARK(BM_MujocoRaw)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

void BM_MujocoEnvStep(benchmark::State& state) {
  const std::string task = kTasks[state.range(0)];
  const auto env = sim::make_env(task, {});
  std::vector<double> obs(env->spec().observation_size);
  ActionTape tape(env->spec());
  std::uint64_t episode = 1;
  env->reset(episode, obs);
  for (auto _ : state) {
    const auto r = env->step(tape.next(), obs);
    if (r.terminated || r.truncated) env->reset(++episode, obs);
  }
  state.SetLabel(task);
  report_steps(state, static_cast<double>(state.iterations()));
}
BENCHMARK(BM_MujocoEnvStep)->DenseRange(0, 2)->Unit(benchmark::kMicrosecond);

// Arguments: task, trunk (0 LSTM, 1 MLP). Each iteration collects >= 5,000 steps of whole
// episodes from 8 environments (the defaults of `quadcrl train`).
void BM_MujocoRollout(benchmark::State& state) {
  const std::string task = kTasks[state.range(0)];
  workers::RolloutCollector collector([&task] { return sim::make_env(task, {}); }, 8, 1);
  const int obs = collector.spec().observation_size, act = collector.spec().action_size;
  const policy::PolicySpec spec = state.range(1) == 0 ? policy::thesis_policy(obs, act) : policy::mlp_policy(obs, act);
  policy::GaussianPolicy<float> p(spec);
  std::vector<float> theta(p.parameter_count());
  p.initialize(theta, 1);
  policy::ObservationNormalizer normalizer(obs);
  std::int64_t steps = 0;
  for (auto _ : state) steps += collector.collect(p, theta.data(), normalizer, 5000, 0).env_steps;
  state.SetLabel(task + ", " + policy::trunk_name(spec.trunk) + ", 8 envs");
  report_steps(state, static_cast<double>(steps));
}
BENCHMARK(BM_MujocoRollout)->ArgsProduct({{0, 1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
