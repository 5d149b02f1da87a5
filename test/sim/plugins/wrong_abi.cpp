// A plugin built for another ABI version: quadcrl must refuse it by name.
#include "sim/plugins/env_plugin.hpp"

QUADCRL_ENV_PLUGIN_EXPORT int quadcrl_env_plugin_abi() { return QUADCRL_ENV_PLUGIN_ABI + 998; }
QUADCRL_ENV_PLUGIN_EXPORT quadcrl::sim::Env* quadcrl_create_env(const char*) { return nullptr; }
QUADCRL_ENV_PLUGIN_EXPORT void quadcrl_destroy_env(quadcrl::sim::Env*) {}
