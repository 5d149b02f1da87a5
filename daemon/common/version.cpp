#include "daemon/common/version.hpp"

namespace quadcrl::daemon {

// QUADCRL_VERSION and QUADCRL_GIT_COMMIT come from daemon/common/CMakeLists.txt.
std::string version_line(const std::string& program) {
  return program + " " + QUADCRL_VERSION + " (commit " + QUADCRL_GIT_COMMIT + ")";
}

}  // namespace quadcrl::daemon
