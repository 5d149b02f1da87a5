// An example environment plugin (sim/plugins/env_plugin.hpp): a point mass on a line, pushed by a
// force, to be brought to the origin and held there.
//   observation: position x (m), velocity v (m/s)
//   action:      force in [−1, 1] N on 1 kg, clipped (bounds [−1, 1]: the policy's actions
//                arrive unscaled; see sim/env.hpp on action scaling)
//   reward:      −(x² + 0.1 v² + 0.01 a²) per 0.05-s step; −100 and the end when |x| > 5 m
//   episodes:    200 steps from x uniform in ±2 m
// Build it like examples/plugin/CMakeLists.txt does, then
//   quadcrl train --task plugin:$PWD/libquadcrl_point_mass.so --policy mlp
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "sim/plugins/env_plugin.hpp"

namespace {

using quadcrl::sim::Env;
using quadcrl::sim::EnvSpec;
using quadcrl::sim::StepResult;

class PointMass final : public Env {
 public:
  PointMass() {
    spec_.name = "point-mass";
    spec_.observation_size = 2;
    spec_.action_size = 1;
    spec_.action_low = {-1.0};
    spec_.action_high = {1.0};
    spec_.control_period_s = kDt;
    spec_.max_episode_steps = 200;
  }

  const EnvSpec& spec() const override { return spec_; }

  void reset(std::uint64_t seed, std::span<double> observation) override {
    std::mt19937_64 rng(seed);
    x_ = std::uniform_real_distribution<double>(-2.0, 2.0)(rng);
    v_ = 0;
    steps_ = 0;
    observe(observation);
  }

  StepResult step(std::span<const double> action, std::span<double> observation) override {
    const double a = std::clamp(action[0], -1.0, 1.0);
    v_ += a * kDt;
    x_ += v_ * kDt;
    ++steps_;
    StepResult r;
    r.terminated = std::abs(x_) > 5.0;
    r.truncated = !r.terminated && steps_ >= spec_.max_episode_steps;
    r.reward = r.terminated ? -100.0 : -(x_ * x_ + 0.1 * v_ * v_ + 0.01 * a * a);
    r.info.elapsed_steps = steps_;
    r.info.time_s = steps_ * kDt;
    observe(observation);
    return r;
  }

 private:
  static constexpr double kDt = 0.05;
  void observe(std::span<double> o) const {
    o[0] = x_;
    o[1] = v_;
  }

  EnvSpec spec_;
  double x_ = 0, v_ = 0;
  std::int64_t steps_ = 0;
};

}  // namespace

QUADCRL_ENV_PLUGIN_EXPORT int quadcrl_env_plugin_abi() { return QUADCRL_ENV_PLUGIN_ABI; }

QUADCRL_ENV_PLUGIN_EXPORT quadcrl::sim::Env* quadcrl_create_env(const char* /*options*/) {
  try {
    return new PointMass();
  } catch (...) {
    return nullptr;  // no exception crosses the C boundary
  }
}

QUADCRL_ENV_PLUGIN_EXPORT void quadcrl_destroy_env(quadcrl::sim::Env* env) { delete env; }
