// A plugin whose constructor records the effective uid it was loaded with into the file
// $QUADCRL_TEST_EUID_FILE names: quadcrld must load a client's plugin as that client. It
// exports no environment, so the job then fails.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>

#include "sim/plugins/env_plugin.hpp"

namespace {

__attribute__((constructor)) void record_euid() {
  const char* path = std::getenv("QUADCRL_TEST_EUID_FILE");
  if (!path) return;
  if (FILE* out = std::fopen(path, "w")) {
    std::fprintf(out, "%u\n", static_cast<unsigned>(::geteuid()));
    std::fclose(out);
  }
}

}  // namespace

QUADCRL_ENV_PLUGIN_EXPORT int quadcrl_env_plugin_abi() { return QUADCRL_ENV_PLUGIN_ABI; }
