// A plugin task whose step() never returns (it waits for signals forever, as user code stuck
// in a system call or a loop does): what quadcrld's stop deadline is for.
#include <unistd.h>

#include "sim/plugins/env_plugin.hpp"
#include "test/sim/plugins/one_dimensional_spec.hpp"

namespace {

class Hangs final : public quadcrl::sim::Env {
 public:
  const quadcrl::sim::EnvSpec& spec() const override { return spec_; }
  void reset(std::uint64_t, std::span<double> observation) override { observation[0] = 0.0; }
  quadcrl::sim::StepResult step(std::span<const double>, std::span<double>) override {
    for (;;) ::pause();
  }

 private:
  const quadcrl::sim::EnvSpec spec_ = quadcrl::testing::one_dimensional_spec("hangs");
};

}  // namespace

QUADCRL_ENV_PLUGIN_EXPORT int quadcrl_env_plugin_abi() { return QUADCRL_ENV_PLUGIN_ABI; }
QUADCRL_ENV_PLUGIN_EXPORT quadcrl::sim::Env* quadcrl_create_env(const char*) { return new Hangs(); }
QUADCRL_ENV_PLUGIN_EXPORT void quadcrl_destroy_env(quadcrl::sim::Env* env) { delete env; }
