// A plugin whose observation turns NaN on its second step (and whose reward is infinite on its
// third, after a reset): quadcrl must name what the plugin returned, not blame the action its
// policy computed from it.
#include <cmath>
#include <limits>

#include "sim/plugins/env_plugin.hpp"

namespace {

class Diverges final : public quadcrl::sim::Env {
 public:
  const quadcrl::sim::EnvSpec& spec() const override { return spec_; }
  void reset(std::uint64_t seed, std::span<double> observation) override {
    steps_ = 0;
    observation[0] = 0.0;
    observation[1] = seed == 7 ? std::numeric_limits<double>::quiet_NaN() : 0.0;  // seed 7: NaN from the start
  }
  quadcrl::sim::StepResult step(std::span<const double>, std::span<double> observation) override {
    ++steps_;
    observation[0] = steps_ == 2 ? std::numeric_limits<double>::quiet_NaN() : 0.0;
    observation[1] = 0.0;
    quadcrl::sim::StepResult result;
    result.reward = steps_ == 3 ? std::numeric_limits<double>::infinity() : 0.0;
    return result;
  }

 private:
  const quadcrl::sim::EnvSpec spec_{.name = "diverges",
                                    .observation_size = 2,
                                    .action_size = 1,
                                    .action_low = {-1.0},
                                    .action_high = {1.0},
                                    .control_period_s = 1.0,
                                    .max_episode_steps = 10};
  int steps_ = 0;
};

}  // namespace

QUADCRL_ENV_PLUGIN_EXPORT int quadcrl_env_plugin_abi() { return QUADCRL_ENV_PLUGIN_ABI; }
QUADCRL_ENV_PLUGIN_EXPORT quadcrl::sim::Env* quadcrl_create_env(const char*) { return new Diverges(); }
QUADCRL_ENV_PLUGIN_EXPORT void quadcrl_destroy_env(quadcrl::sim::Env* env) { delete env; }
