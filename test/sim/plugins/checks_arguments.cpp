// A plugin that checks its step arguments with sim/env.hpp's check_step_arguments, as the
// built-in environments do: it must load (the helper is in the header, so nothing of
// quadcrl's has to be exported to it) and run.
#include "sim/plugins/env_plugin.hpp"
#include "test/sim/plugins/one_dimensional_spec.hpp"

namespace {

class Counter final : public quadcrl::sim::Env {
 public:
  const quadcrl::sim::EnvSpec& spec() const override { return spec_; }
  void reset(std::uint64_t, std::span<double> observation) override { observation[0] = total_ = 0; }
  quadcrl::sim::StepResult step(std::span<const double> action, std::span<double> observation) override {
    quadcrl::sim::check_step_arguments(spec_, action, observation);
    observation[0] = total_ += action[0];
    return {};
  }

 private:
  const quadcrl::sim::EnvSpec spec_ = quadcrl::testing::one_dimensional_spec("counter");
  double total_ = 0;
};

}  // namespace

QUADCRL_ENV_PLUGIN_EXPORT int quadcrl_env_plugin_abi() { return QUADCRL_ENV_PLUGIN_ABI; }
QUADCRL_ENV_PLUGIN_EXPORT quadcrl::sim::Env* quadcrl_create_env(const char*) { return new Counter(); }
QUADCRL_ENV_PLUGIN_EXPORT void quadcrl_destroy_env(quadcrl::sim::Env* env) { delete env; }
