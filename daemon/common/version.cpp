#include "daemon/common/version.hpp"

#include "daemon/common/version_commit.hpp"  // generated at every build (write_version_commit.cmake)

namespace quadcrl::daemon {

// QUADCRL_VERSION comes from daemon/common/CMakeLists.txt.
std::string version_line(const std::string& program) {
  return program + " " + QUADCRL_VERSION + " (commit " + QUADCRL_GIT_COMMIT + ")";
}

}  // namespace quadcrl::daemon
