// What the tests of the installed programs share: running a shell command with its output,
// and running one as if the source and build trees were gone.
#pragma once

#include <cstdio>
#include <memory>
#include <regex>
#include <string>

namespace quadcrl::test {

struct CommandResult {
  int status;          // as from std::system (0: exit 0)
  std::string output;  // stdout and stderr
};

// Runs `command` with sh, its output captured.
inline CommandResult run_command(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(::popen((command + " 2>&1").c_str(), "r"), ::pclose);
  std::string output;
  char buffer[4096];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe.get())) > 0;) output.append(buffer, n);
  return {::pclose(pipe.release()), output};
}

// Whether `output` is what `program --version` prints: "quadcrld 0.1.0 (commit 3c6812a)\n".
inline bool is_version_line(const std::string& program, const std::string& output) {
  return std::regex_match(output, std::regex(program + R"( \d+\.\d+\.\d+ \(commit \S+\)\n)"));
}

// A shell command that runs `command` (a shell command without single quotes) in a mount
// namespace of its own (unshare -m: root only) with an empty read-only tmpfs over the source
// and the build tree, so that whatever it would read there is missing.
inline std::string with_source_and_build_trees_hidden(const std::string& command) {
  const auto hide = [](const std::string& tree) {
    return "if [ -d " + tree + " ]; then mount -t tmpfs -o ro,size=1m quadcrl-hidden " + tree + "; fi && ";
  };
  // The build tree first: it may lie inside the source tree.
  return "unshare --mount --propagation private sh -c '" + hide(QUADCRL_BINARY_DIR) + hide(QUADCRL_SOURCE_DIR) + command + "'";
}

}  // namespace quadcrl::test
