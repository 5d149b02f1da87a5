// Simulator throughput on one core: physics substeps/s and control steps/s per task, beside a
// bare ODE rigid body stepped in the same run (the floor the quadcopter model adds to).
//   build/release/test/bench/bench_sim --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <vector>

#include <benchmark/benchmark.h>
#include <ode/ode.h>

#include "sim/quadcopter/quad_task.hpp"

namespace {

using quadcrl::sim::PhysicsBackend;
using quadcrl::sim::QuadTask;
using quadcrl::sim::TaskConfig;
using quadcrl::sim::TaskKind;

void report(benchmark::State& state, double substeps_per_iteration) {
  state.counters["substeps_per_s"] =
      benchmark::Counter(substeps_per_iteration * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["control_steps_per_s"] =
      benchmark::Counter(substeps_per_iteration / 25.0 * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// One free rigid body with a force and torque re-applied each step: what ODE costs alone.
void BM_BareOdeBody(benchmark::State& state) {
  dInitODE2(0);
  dWorldID world = dWorldCreate();
  dWorldSetGravity(world, 0, 0, 9.81);
  dBodyID body = dBodyCreate(world);
  dMass m;
  dMassSetParameters(&m, 0.42, 0, 0, 0, 4.2e-3, 4.2e-3, 8.3e-3, 0, 0, 0);
  dBodySetMass(body, &m);
  for (auto _ : state) {
    dBodyAddRelForce(body, 0, 0, -0.42 * 9.81);
    dBodyAddRelTorque(body, 1e-5, -1e-5, 0);
    dWorldStep(world, 0.002);
  }
  benchmark::DoNotOptimize(dBodyGetPosition(body));
  dWorldDestroy(world);
  report(state, 1.0);
}
BENCHMARK(BM_BareOdeBody);

void BM_TaskStep(benchmark::State& state, TaskKind kind, PhysicsBackend physics) {
  TaskConfig config;
  config.kind = kind;
  config.physics = physics;
  config.disturbance.wind_force_n = {0.4, 0.0, 0.0};
  config.disturbance.gust_sigma_n = 0.1;
  QuadTask task(config);
  std::vector<double> obs(task.spec().observation_size);
  task.reset(1, obs);
  const double action[2] = {0.1, -0.1};
  for (auto _ : state) {
    const auto r = task.step(action, obs);
    // Keep the episode alive and bounded: pole tasks fall without a controller.
    if (r.terminated || r.truncated) task.reset(1, obs);
  }
  report(state, config.substeps_per_step());
}
BENCHMARK_CAPTURE(BM_TaskStep, hover_ode, TaskKind::kHover, PhysicsBackend::kOde);
BENCHMARK_CAPTURE(BM_TaskStep, pole_ode, TaskKind::kPole, PhysicsBackend::kOde);
BENCHMARK_CAPTURE(BM_TaskStep, pole_free_ode, TaskKind::kPoleFree, PhysicsBackend::kOde);
BENCHMARK_CAPTURE(BM_TaskStep, hover_cvode, TaskKind::kHover, PhysicsBackend::kCvode);

}  // namespace

BENCHMARK_MAIN();
