// Every path of the source tree README.md, CONTRIBUTING.md and docs/*.md name (sim/…, policy/…, shm/…,
// workers/…, daemon/…, scripts/…, test/…, docs/…, examples/…; `a.{b,c}` is a.b and a.c)
// exists, so that the docs follow the layout when it moves.
#include <filesystem>
#include <regex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "test/daemon/process_helpers.hpp"

namespace {

namespace fs = std::filesystem;
const fs::path kSource = QUADCRL_SOURCE_DIR;

// "x.{a,b}" → {"x.a", "x.b"}; a path without braces stays as it is.
std::vector<std::string> expand_braces(const std::string& path) {
  const std::size_t open = path.find('{'), close = path.find('}');
  if (open == std::string::npos || close == std::string::npos || close < open) return {path};
  std::vector<std::string> out;
  const std::string head = path.substr(0, open), tail = path.substr(close + 1);
  std::string choices = path.substr(open + 1, close - open - 1) + ",";
  for (std::size_t start = 0, comma; (comma = choices.find(',', start)) != std::string::npos; start = comma + 1)
    out.push_back(head + choices.substr(start, comma - start) + tail);
  return out;
}

// The source-tree paths a Markdown text names (not those inside another path, such as
// build/release/test/bench/).
std::vector<std::string> named_paths(const std::string& text) {
  static const std::regex path(
      R"((^|[^A-Za-z0-9_./-])((sim|policy|shm|workers|daemon|scripts|test|docs|examples)/[A-Za-z0-9_./{},-]*))");
  std::vector<std::string> out;
  for (auto m = std::sregex_iterator(text.begin(), text.end(), path); m != std::sregex_iterator(); ++m) {
    std::string p = (*m)[2];
    while (p.ends_with('.') || p.ends_with(',')) p.pop_back();
    for (const std::string& one : expand_braces(p)) out.push_back(one);
  }
  return out;
}

TEST(FileReferences, ExpandBracesAndSkipBuildPaths) {
  EXPECT_EQ(named_paths("see `daemon/systemd/soiamd.{service,socket}`, and build/release/test/bench/x."),
            (std::vector<std::string>{"daemon/systemd/soiamd.service", "daemon/systemd/soiamd.socket"}));
  EXPECT_EQ(named_paths("(`policy/soiam/`) and sim/env.hpp."), (std::vector<std::string>{"policy/soiam/", "sim/env.hpp"}));
}

TEST(FileReferences, EveryNamedPathExists) {
  std::vector<fs::path> files{kSource / "README.md", kSource / "CONTRIBUTING.md"};
  for (const auto& entry : fs::directory_iterator(kSource / "docs"))
    if (entry.path().extension() == ".md") files.push_back(entry.path());
  int checked = 0;
  for (const fs::path& file : files)
    for (const std::string& p : named_paths(quadcrl::test::file_text(file))) {
      EXPECT_TRUE(fs::exists(kSource / p)) << fs::relative(file, kSource).string() << " names " << p << ", which does not exist";
      ++checked;
    }
  EXPECT_GT(checked, 40);
}

}  // namespace
