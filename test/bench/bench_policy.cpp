// Policy and update costs on one core:
//   - forward µs per step at batch 1 and 16 (LSTM and MLP), as in a rollout;
//   - one TRPO update on 5,000 samples, with the time split into gradient, Fisher-vector
//     products and line search (counters), and the L-BFGS value fit on the same batch;
//   - collecting 5,000 hover steps with the policy in the loop (the rollout share);
//   - the hover update on its real batch, serially and as worker 0 of a sync:2 group
//     (BM_HoverUpdate, BM_HoverSyncUpdate), split by phase.
//   build/release/test/bench/bench_policy --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <map>
#include <random>
#include <string>
#include <utility>

#include <benchmark/benchmark.h>

#include "policy/networks/narrow_product.hpp"
#include "policy/networks/value_function.hpp"
#include "policy/trpo/trpo.hpp"
#include "shm/parameter_store.hpp"
#include "shm/sync_group.hpp"
#include "sim/env_factory.hpp"
#include "workers/concurrent/sync_reducer.hpp"
#include "workers/concurrent/sync_worker.hpp"
#include "workers/concurrent/worker_process.hpp"
#include "workers/training/rollout.hpp"
#include "workers/training/serial_trainer.hpp"

namespace {

using namespace quadcrl;

policy::PolicySpec spec_for(int trunk) { return trunk == 0 ? policy::thesis_policy(8, 2) : policy::mlp_policy(8, 2); }

void BM_PolicyStep(benchmark::State& state) {
  const policy::PolicySpec spec = spec_for(static_cast<int>(state.range(0)));
  const int batch = static_cast<int>(state.range(1));
  policy::GaussianPolicy<float> p(spec);
  std::vector<float> theta(p.parameter_count());
  p.initialize(theta, 1);
  const policy::Matrix<float> obs = policy::Matrix<float>::Random(8, batch);
  const std::vector<float> continues(batch, 1.0f);
  policy::RecurrentState<float> s{policy::Matrix<float>::Zero(spec.trunk_size, batch),
                                  policy::Matrix<float>::Zero(spec.trunk_size, batch)};
  policy::PolicyCache<float> cache;
  for (auto _ : state) {
    p.evaluate(theta.data(), obs, 1, batch, continues, &s, cache);
    p.network().copy_final_state(cache.net, s);
    benchmark::DoNotOptimize(cache.mean.data());
  }
  state.SetLabel(policy::trunk_name(spec.trunk) + " batch " + std::to_string(batch));
  state.counters["us_per_env_step"] = benchmark::Counter(static_cast<double>(state.iterations()) * batch,
                                                         benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}
BENCHMARK(BM_PolicyStep)->Args({0, 1})->Args({0, 16})->Args({1, 1})->Args({1, 16})->Unit(benchmark::kMicrosecond);

// One LSTM time step's recurrent product, W (512 × 128) · h (128 × B), at a rollout's and a
// Fisher subsample's widths: Eigen's GEMM (arg 0) against add_narrow_product (arg 1).
void BM_NarrowProduct(benchmark::State& state) {
  const int columns = static_cast<int>(state.range(1));
  const policy::Matrix<float> w = policy::Matrix<float>::Random(512, 128), x = policy::Matrix<float>::Random(128, columns);
  policy::Matrix<float> y = policy::Matrix<float>::Zero(512, columns);
  for (auto _ : state) {
    if (state.range(0) == 0)
      y.noalias() += w * x;
    else
      policy::add_narrow_product(w.data(), 512, 128, x.data(), columns, y.data());
    benchmark::DoNotOptimize(y.data());
  }
  state.SetLabel(std::string(state.range(0) == 0 ? "Eigen GEMM" : "narrow product") + ", " + std::to_string(columns) +
                 " columns");
}
BENCHMARK(BM_NarrowProduct)->ArgsProduct({{0, 1}, {1, 2, 8, 16}})->Unit(benchmark::kMicrosecond);

// 5,000 samples as 8 sequences of 625 steps, one episode each.
policy::PolicyBatch synthetic_batch() {
  policy::PolicyBatch b;
  b.steps = 625;
  b.batch = 8;
  const int n = b.steps * b.batch;
  std::mt19937_64 rng(1);
  std::normal_distribution<float> normal;
  b.observations = policy::Matrix<float>::NullaryExpr(8, n, [&] { return normal(rng); });
  b.actions = policy::Matrix<float>::NullaryExpr(2, n, [&] { return normal(rng); });
  for (int k = 0; k < n; ++k) {
    b.continues.push_back(k < b.batch ? 0.0f : 1.0f);
    b.weights.push_back(1.0f);
    b.advantages.push_back(normal(rng));
  }
  return b;
}

void BM_TrpoUpdate(benchmark::State& state) {
  const policy::PolicySpec spec = spec_for(static_cast<int>(state.range(0)));
  policy::GaussianPolicy<float> p(spec);
  std::vector<float> theta(p.parameter_count());
  const policy::PolicyBatch batch = synthetic_batch();
  policy::TrpoConfig config;
  config.fisher_subsample = static_cast<int>(state.range(1));
  double gradient = 0, fisher = 0, line_search = 0;
  for (auto _ : state) {
    p.initialize(theta, 1);
    const policy::TrpoStats s = policy::trpo_update(p, theta, batch, config);
    gradient += s.gradient_s;
    fisher += s.fisher_s;
    line_search += s.line_search_s;
  }
  const double n = static_cast<double>(state.iterations());
  state.SetLabel(policy::trunk_name(spec.trunk) + ", Fisher on every " + std::to_string(config.fisher_subsample) + "th sequence");
  state.counters["gradient_s"] = gradient / n;
  state.counters["fisher_s"] = fisher / n;
  state.counters["line_search_s"] = line_search / n;
}
BENCHMARK(BM_TrpoUpdate)->Args({0, 1})->Args({0, 5})->Args({1, 1})->Args({1, 5})->Unit(benchmark::kMillisecond);

void BM_ValueFit(benchmark::State& state) {
  const policy::PolicySpec spec = spec_for(static_cast<int>(state.range(0)));
  policy::ValueFunction value(workers::value_spec_for(spec));
  std::vector<float> phi(value.parameter_count());
  const policy::PolicyBatch b = synthetic_batch();
  policy::ValueBatch vb{b.observations, b.steps, b.batch, b.continues, b.weights, b.advantages, {}};
  const policy::ValueFitConfig config{static_cast<int>(state.range(1)), 0.0};
  for (auto _ : state) {
    value.initialize(phi, 1);
    benchmark::DoNotOptimize(value.fit(phi, vb, config).loss_after);
  }
  state.SetLabel(policy::trunk_name(spec.trunk) + ", " + std::to_string(config.max_iterations) + " L-BFGS iterations");
}
BENCHMARK(BM_ValueFit)->Args({0, 20})->Args({1, 20})->Unit(benchmark::kMillisecond);

void BM_HoverRollout(benchmark::State& state) {
  const policy::PolicySpec spec = spec_for(static_cast<int>(state.range(0)));
  const int threads = static_cast<int>(state.range(1));
  workers::RolloutCollector collector([] { return sim::make_env("hover", {}); }, 8, 1, threads);
  policy::GaussianPolicy<float> p(spec);
  std::vector<float> theta(p.parameter_count());
  p.initialize(theta, 1);
  policy::ObservationNormalizer normalizer(8);
  std::int64_t steps = 0;
  for (auto _ : state) steps += collector.collect(p, theta.data(), normalizer, 5000, 0).env_steps;
  state.SetLabel(policy::trunk_name(spec.trunk) + ", 8 envs on " + std::to_string(threads) +
                 " threads, >= 5000 steps of whole episodes");
  state.counters["env_steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}
// Wall time is what threads buy (the CPU time counts the calling thread only).
BENCHMARK(BM_HoverRollout)
    ->ArgNames({"mlp", "threads"})
    ->ArgsProduct({{0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The update a hover training run makes, on its real batch: 8 environments, 40-s episodes
// (8 sequences of ≥ 800 steps, ≥ 6,400 samples), wind 0.4 N and gusts 0.1 N, real rewards and
// GAE advantages. A small initial σ makes a fresh policy's episodes last as long as a learned
// one's (the flight controller holds the hover; the policy only trims it), so each benchmark
// iteration is one SerialTrainer::iterate() of a run at that stage. The counters split it as
// UpdateReport and TrpoStats do: rollout, gradient, Fisher products, line search, value fit
// (and its L-BFGS evaluations); update_s is everything but the rollout.
workers::TrainerConfig hover_update_config(const benchmark::State& state) {
  workers::TrainerConfig config;
  config.task = "hover";
  config.env.wind_force_n = {0.4, 0.0, 0.0};
  config.env.gust_sigma_n = 0.1;
  config.network = state.range(0) == 0 ? policy::Trunk::kLstm : policy::Trunk::kMlp;
  config.batch_steps = 6400;
  config.initial_sigma = 0.05;
  config.value_fit.window = static_cast<int>(state.range(1));
  config.value_fit.subsample = static_cast<int>(state.range(2));
  config.value_fit.relative_decrease = static_cast<double>(state.range(3)) * 1e-4;
  config.value_fit.max_iterations = static_cast<int>(state.range(4));
  if (state.range(5) == 1) config.value_network = policy::Trunk::kMlp;
  return config;
}

// Times `trainer`'s iterations and reports their split as counters, averaged.
void time_updates(benchmark::State& state, workers::SerialTrainer& trainer) {
  std::map<std::string, double> sums;
  for (auto _ : state) {
    const workers::UpdateReport r = trainer.iterate();
    for (const auto& [name, value] : {std::pair<const char*, double>{"rollout_s", r.rollout_s},
                                      {"update_s", r.update_s},
                                      {"gradient_s", r.trpo.gradient_s},
                                      {"fisher_s", r.trpo.fisher_s},
                                      {"fisher_products", r.trpo.fisher_products},
                                      {"line_search_s", r.trpo.line_search_s},
                                      {"value_fit_s", r.value_fit_s},
                                      {"value_evaluations", r.value_evaluations},
                                      {"samples", static_cast<double>(r.batch_steps)},
                                      {"episode_s", r.mean_episode_s}})
      sums[name] += value;
  }
  for (const auto& [name, sum] : sums) state.counters[name] = benchmark::Counter(sum, benchmark::Counter::kAvgIterations);
}

void BM_HoverUpdate(benchmark::State& state) {
  const workers::TrainerConfig config = hover_update_config(state);
  workers::SerialTrainer trainer(config);
  trainer.iterate();  // sizes the buffers
  time_updates(state, trainer);
  // What a multi-host sync update reduces (scripts/bench-scale's cost model).
  state.counters["theta_size"] = static_cast<double>(trainer.theta().size());
  state.counters["phi_size"] = static_cast<double>(trainer.phi().size());
  state.SetLabel(policy::trunk_name(config.network) + " hover, 8 envs x 40-s episodes");
}

// The same update made by a sync group of two processes (this one and a forked partner,
// each worker 0 or 1 of the job as `quadcrl train --mode sync --workers 2` makes them: half
// the batch and 4 of the 8 environments, every quantity reduced over the group). Both start
// from one checkpoint after a serial update; worker 0's split is reported. Beside
// BM_HoverUpdate's row it gives sync's scaling by phase, measured in the same run.
void BM_HoverSyncUpdate(benchmark::State& state) {
  const workers::TrainerConfig job = hover_update_config(state);
  const policy::Checkpoint start = [&] {
    workers::SerialTrainer serial(job);
    serial.iterate();
    return serial.checkpoint();
  }();
  const auto theta = static_cast<std::int64_t>(start.theta.size()), phi = static_cast<std::int64_t>(start.phi.size());
  const int observations = start.policy.observation_size;
  const shm::StoreLayout layout{theta, phi, 2, 16, 2 * observations + 1, workers::sync_buffer_size(theta, phi, observations)};
  const std::string id = "bench-sync-update-" + std::to_string(::getpid());
  shm::ParameterStore store = shm::ParameterStore::create(id, layout);
  const std::int64_t rounds = 1 + static_cast<std::int64_t>(state.max_iterations);  // the first sizes the buffers
  const pid_t partner = ::fork();
  if (partner == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // a failed benchmark leaves no partner waiting at a barrier
    shm::ParameterStore attached = shm::ParameterStore::attach(id, layout);
    shm::SyncGroup group(attached, 1);
    group.rejoin();
    workers::SyncReducer reducer(group);
    workers::SerialTrainer trainer(workers::worker_config(job, 1, 2), start, &reducer);
    for (std::int64_t k = 0; k < rounds; ++k) trainer.iterate();
    ::_exit(0);
  }
  shm::SyncGroup group(store, 0);
  group.rejoin();
  workers::SyncReducer reducer(group);
  workers::SerialTrainer trainer(workers::worker_config(job, 0, 2), start, &reducer);
  trainer.iterate();
  time_updates(state, trainer);
  ::waitpid(partner, nullptr, 0);
  state.SetLabel(policy::trunk_name(job.network) + " hover, sync:2, worker 0 of 2 (4 of 8 envs)");
}
BENCHMARK(BM_HoverUpdate)
    ->ArgNames({"mlp", "window", "every", "decrease_1e4", "iterations", "mlp_value"})
    ->Args({0, 0, 1, 0, 20, 0})  // the thesis's value fit: whole sequences, all of them
    ->Args({0, 50, 1, 0, 20, 0})
    ->Args({0, 50, 4, 0, 20, 0})  // the defaults
    ->Args({0, 50, 4, 0, 10, 0})
    ->Args({0, 50, 4, 0, 20, 1})  // an MLP value network beside the LSTM policy
    ->Args({1, 0, 1, 0, 20, 0})
    ->Args({1, 50, 4, 0, 20, 0})  // the defaults
    ->Args({1, 50, 4, 0, 10, 0})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);
BENCHMARK(BM_HoverSyncUpdate)
    ->ArgNames({"mlp", "window", "every", "decrease_1e4", "iterations", "mlp_value"})
    ->Args({0, 50, 4, 0, 20, 0})  // the defaults
    ->Args({0, 50, 4, 0, 20, 1})  // an MLP value network beside the LSTM policy
    ->Args({1, 50, 4, 0, 20, 0})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(5);

// Adding one Δθ of the thesis's LSTM policy into shared memory (HOGWILD relaxed stores),
// the per-update cost an asynchronous worker pays to publish its step.
void BM_PushDelta(benchmark::State& state) {
  const policy::GaussianPolicy<float> p(policy::thesis_policy(8, 2));
  const shm::StoreLayout layout{p.parameter_count(), 1, 1, 16, 8};
  shm::ParameterStore store = shm::ParameterStore::create("bench-push-" + std::to_string(::getpid()), layout);
  const std::vector<float> delta(p.parameter_count(), 1e-6f);
  const auto mode = state.range(0) == 0 ? shm::Accumulate::kHogwild : shm::Accumulate::kLossless;
  for (auto _ : state) store.add_theta(delta, mode);
  state.SetLabel(std::to_string(p.parameter_count()) + " floats, " + (state.range(0) == 0 ? "HOGWILD" : "lossless CAS"));
}
BENCHMARK(BM_PushDelta)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// One allreduce of sync mode between two processes (this one and a forked partner looping on
// the same group): the barrier's wake-up latency for a scalar, plus the copying for a vector
// the size of the LSTM policy's θ. A sync update runs dozens (every Fisher product, every
// L-BFGS evaluation).
void BM_SyncAllreduce(benchmark::State& state) {
  const auto values = static_cast<std::int64_t>(state.range(0));
  const shm::StoreLayout layout{1, 1, 2, 16, 8, values + 8};
  const std::string id = "bench-sync-" + std::to_string(::getpid());
  shm::ParameterStore store = shm::ParameterStore::create(id, layout);
  const std::int64_t rounds = 1 + static_cast<std::int64_t>(state.max_iterations);
  const pid_t partner = ::fork();
  if (partner == 0) {
    shm::ParameterStore attached = shm::ParameterStore::attach(id, layout);
    shm::SyncGroup group(attached, 1);
    group.rejoin();
    std::vector<double> mine(values, 1.0);
    for (std::int64_t k = 0; k < rounds; ++k) group.sum(mine);
    ::_exit(0);
  }
  shm::SyncGroup group(store, 0);
  group.rejoin();
  std::vector<double> mine(values, 1.0);
  group.sum(mine);  // the partner is running
  for (auto _ : state) group.sum(mine);
  ::waitpid(partner, nullptr, 0);
  state.SetLabel(std::to_string(values) + " doubles, 2 processes");
}
BENCHMARK(BM_SyncAllreduce)->Arg(1)->Arg(133252)->Unit(benchmark::kMicrosecond)->Iterations(2000);

}  // namespace

BENCHMARK_MAIN();
