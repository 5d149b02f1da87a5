// Environment plugins: the example loads and steps through make_env, and so does a plugin
// that calls check_step_arguments; libraries without the factory, of another ABI version,
// built with another std::string, or missing are refused with a message naming the problem.
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim/env_factory.hpp"
#include "sim/plugins/env_plugin.hpp"

namespace quadcrl::sim {
namespace {

const std::string kExample = std::string(QUADCRL_BINARY_DIR) + "/examples/plugin/libquadcrl_point_mass.so";
const std::string kPlugins = std::string(QUADCRL_BINARY_DIR) + "/test/";

std::string refusal(const std::string& library) {
  try {
    make_plugin_env(library);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "accepted";
}

TEST(EnvPlugin, TheExampleLoadsAndStepsThroughTheFactory) {
  ASSERT_TRUE(is_task("plugin:" + kExample));
  const auto env = make_env("plugin:" + kExample, {});
  const EnvSpec& s = env->spec();
  EXPECT_EQ(s.name, "point-mass");
  ASSERT_EQ(s.observation_size, 2);
  std::vector<double> obs(2);
  env->reset(3, obs);
  const double x0 = obs[0];
  EXPECT_LE(std::abs(x0), 2.0);
  const double push[1] = {x0 > 0 ? -1.0 : 1.0};
  StepResult r;
  for (int k = 0; k < 10; ++k) r = env->step(push, obs);
  EXPECT_LT(std::abs(obs[0]), std::abs(x0));  // pushed towards the origin
  EXPECT_LT(r.reward, 0.0);
  const double nan[1] = {std::nan("")};
  EXPECT_THROW(env->step(nan, obs), std::invalid_argument);  // checked before the plugin sees it
  const auto second = make_env("plugin:" + kExample, {});    // loaded once, two environments
  EXPECT_EQ(second->spec().name, "point-mass");
}

TEST(EnvPlugin, BrokenLibrariesAreRefusedNamingTheProblem) {
  const std::string no_factory = refusal(kPlugins + "libquadcrl_test_plugin_no_factory.so");
  EXPECT_NE(no_factory.find("does not export quadcrl_create_env"), std::string::npos) << no_factory;
  const std::string wrong_abi = refusal(kPlugins + "libquadcrl_test_plugin_wrong_abi.so");
  EXPECT_NE(wrong_abi.find("ABI version 1000"), std::string::npos) << wrong_abi;
  EXPECT_NE(wrong_abi.find("speaks version 2"), std::string::npos) << wrong_abi;
  const std::string old_string = refusal(kPlugins + "libquadcrl_test_plugin_old_string_abi.so");
  EXPECT_NE(old_string.find("built with the old std::string ABI (_GLIBCXX_USE_CXX11_ABI=0)"), std::string::npos) << old_string;
  const std::string missing = refusal(kPlugins + "libnothing.so");
  EXPECT_NE(missing.find("cannot be loaded"), std::string::npos) << missing;
  EXPECT_FALSE(is_task("plugin:"));
}

TEST(EnvPlugin, APluginMayCheckItsArgumentsWithTheHeadersHelper) {
  const auto env = make_plugin_env(kPlugins + "libquadcrl_test_plugin_checks_arguments.so");
  std::vector<double> obs(1);
  env->reset(0, obs);
  const double push[1] = {0.5};
  env->step(push, obs);
  env->step(push, obs);
  EXPECT_EQ(obs[0], 1.0);
}

// What a plugin returns is checked: a NaN observation or an infinite reward is named as the
// plugin's, with the call that returned it.
TEST(EnvPlugin, ANonFiniteObservationOrRewardIsThePluginsAndSaysSo) {
  const auto env = make_plugin_env(kPlugins + "libquadcrl_test_plugin_nan_observation.so");
  std::vector<double> obs(2);
  const double push[1] = {0.5};
  const auto error_of = [&](auto call) -> std::string {
    try {
      call();
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "(no error)";
  };
  EXPECT_EQ(error_of([&] { env->reset(7, obs); }),
            "plugin task diverges: its reset() returned observation[1] = nan; observations must be finite");
  env->reset(0, obs);
  env->step(push, obs);
  EXPECT_EQ(error_of([&] { env->step(push, obs); }),
            "plugin task diverges: its step() returned observation[0] = nan; observations must be finite");
  EXPECT_EQ(error_of([&] { env->step(push, obs); }),
            "plugin task diverges: its step() returned the reward inf; rewards must be finite");
}

}  // namespace
}  // namespace quadcrl::sim
