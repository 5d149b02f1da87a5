// The version of the programs: CMake's project version and the git commit the build was
// made from ("unknown" outside a git checkout).
#pragma once

#include <string>

namespace quadcrl::daemon {

// "quadcrld 0.1.0 (commit 3c6812a)": what `--version` prints for `program`.
std::string version_line(const std::string& program);

}  // namespace quadcrl::daemon
