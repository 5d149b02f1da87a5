// `cmake --install` gives a tree that works on its own: installed to one prefix and moved to
// another, with the source and build trees hidden, its quadcrl trains a MuJoCo task (whose
// model it must find in the tree's share/quadcrl/mujoco) and answers --version. Root only (it
// hides the trees in a mount namespace); it skips otherwise. And the programs' --version.
#include <unistd.h>

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "test/daemon/process_helpers.hpp"
#include "test/package/shell.hpp"

namespace {

namespace fs = std::filesystem;
using quadcrl::test::run_command;

TEST(InstalledTree, MovedAndWithoutTheSourceAndBuildTreesTrainsAMujocoTask) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root: it hides the source and build trees in a mount namespace (unshare -m)";
  if (!QUADCRL_WITH_MUJOCO) GTEST_SKIP() << "built without MuJoCo (QUADCRL_MUJOCO=OFF): the tree holds no task model to find";
  const fs::path dir = quadcrl::test::fresh_dir("installed_tree");
  const auto install =
      run_command("cmake --install " + std::string(QUADCRL_BINARY_DIR) + " --prefix " + (dir / "installed").string());
  ASSERT_EQ(install.status, 0) << install.output;
  fs::rename(dir / "installed", dir / "moved");

  const std::string quadcrl = (dir / "moved/bin/quadcrl").string();
  const auto train = run_command(quadcrl::test::with_source_and_build_trees_hidden(
      "cd / && " + quadcrl + " --version && " + quadcrl +
      " train --task mujoco:inverted-pendulum --policy mlp --batch-steps 500 --max-steps 1000 --out " + (dir / "out").string()));
  EXPECT_EQ(train.status, 0) << train.output;
  EXPECT_NE(train.output.find("quadcrl "), std::string::npos) << train.output;
  EXPECT_TRUE(fs::exists(dir / "out/checkpoint.qcrl")) << train.output;
  fs::remove_all(dir);
}

// In a git checkout the commit is the source tree's own: the one the programs were last built
// from, not the one CMake configured from.
TEST(Programs, PrintTheirVersionAndCommit) {
  const auto head = run_command("git -C " + std::string(QUADCRL_SOURCE_DIR) + " describe --always --abbrev=12");
  for (const std::string program : {"quadcrl", "quadcrld", "soiamd"}) {
    const auto version = run_command(std::string(QUADCRL_BINARY_DIR) + "/bin/" + program + " --version");
    EXPECT_EQ(version.status, 0) << version.output;
    EXPECT_TRUE(quadcrl::test::is_version_line(program, version.output)) << version.output;
    if (head.status == 0) {
      EXPECT_NE(version.output.find("(commit " + head.output.substr(0, head.output.size() - 1)), std::string::npos)
          << version.output << "the source tree is at " << head.output;
    }
  }
}

}  // namespace
