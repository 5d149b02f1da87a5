// A plugin without quadcrl_create_env: quadcrl must say which function is missing.
#include "sim/plugins/env_plugin.hpp"

QUADCRL_ENV_PLUGIN_EXPORT int quadcrl_env_plugin_abi() { return QUADCRL_ENV_PLUGIN_ABI; }
