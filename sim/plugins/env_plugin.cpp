#include "sim/plugins/env_plugin.hpp"

#include <dlfcn.h>

#include <cmath>
#include <map>
#include <stdexcept>

namespace quadcrl::sim {

namespace {

using AbiFunction = int (*)();
using CreateFunction = Env* (*)(const char*);
using DestroyFunction = void (*)(Env*);

struct Plugin {
  CreateFunction create;
  DestroyFunction destroy;
};

[[noreturn]] void refuse(const std::filesystem::path& library, const std::string& problem) {
  throw std::runtime_error("plugin " + library.string() + ": " + problem);
}

template <class Function>
Function symbol(void* handle, const char* name, const std::filesystem::path& library) {
  void* address = ::dlsym(handle, name);
  if (!address) refuse(library, std::string("does not export ") + name + " (see sim/plugins/env_plugin.hpp)");
  return reinterpret_cast<Function>(address);
}

std::string string_abi_name(int code) {
  switch (code) {
    case 1:
      return "the new std::string ABI (_GLIBCXX_USE_CXX11_ABI=1)";
    case 2:
      return "the old std::string ABI (_GLIBCXX_USE_CXX11_ABI=0)";
    case 3:
      return "libc++'s std::string";
    default:
      return "an unknown std::string";
  }
}

// The plugin's QUADCRL_ENV_PLUGIN_ABI against ours: the version first (an older handshake
// may not carry a string ABI at all), then the std::string.
void check_handshake(int abi, const std::filesystem::path& library) {
  const int version = abi & 0xffff, string_abi = abi >> 16;
  if (version != QUADCRL_ENV_PLUGIN_VERSION)
    refuse(library, "was built for plugin ABI version " + std::to_string(version) + ", this quadcrl speaks version " +
                        std::to_string(QUADCRL_ENV_PLUGIN_VERSION) + "; rebuild it against sim/plugins/env_plugin.hpp");
  if (string_abi != QUADCRL_ENV_PLUGIN_STRING_ABI)
    refuse(library, "was built with " + string_abi_name(string_abi) + ", this quadcrl with " +
                        string_abi_name(QUADCRL_ENV_PLUGIN_STRING_ABI) + "; rebuild it with the same compiler settings");
}

// The libraries stay loaded for the life of the process: their environments' code lives there.
const Plugin& load(const std::filesystem::path& library) {
  static std::map<std::filesystem::path, Plugin> loaded;
  const auto absolute = std::filesystem::absolute(library);
  if (const auto it = loaded.find(absolute); it != loaded.end()) return it->second;
  void* handle = ::dlopen(absolute.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) refuse(absolute, std::string("cannot be loaded: ") + ::dlerror());
  check_handshake(symbol<AbiFunction>(handle, "quadcrl_env_plugin_abi", absolute)(), absolute);
  const Plugin p{symbol<CreateFunction>(handle, "quadcrl_create_env", absolute),
                 symbol<DestroyFunction>(handle, "quadcrl_destroy_env", absolute)};
  return loaded.emplace(absolute, p).first->second;
}

// The plugin's environment, destroyed by the plugin (its allocator, its code).
class PluginEnv final : public Env {
 public:
  PluginEnv(Env* env, DestroyFunction destroy) : env_(env), destroy_(destroy) {}
  ~PluginEnv() override { destroy_(env_); }
  PluginEnv(const PluginEnv&) = delete;
  PluginEnv& operator=(const PluginEnv&) = delete;

  const EnvSpec& spec() const override { return env_->spec(); }
  void reset(std::uint64_t seed, std::span<double> observation) override {
    env_->reset(seed, observation);
    check_returned(observation, 0.0, "reset");
  }
  StepResult step(std::span<const double> action, std::span<double> observation) override {
    check_step_arguments(env_->spec(), action, observation);  // whatever the plugin checks
    const StepResult result = env_->step(action, observation);
    check_returned(observation, result.reward, "step");
    return result;
  }

 private:
  // What the plugin returned must be finite: a NaN would otherwise surface later as the NaN
  // action a policy computed from it, blaming quadcrl.
  void check_returned(std::span<const double> observation, double reward, const char* call) const {
    for (std::size_t i = 0; i < observation.size(); ++i)
      if (!std::isfinite(observation[i]))
        throw std::runtime_error("plugin task " + env_->spec().name + ": its " + call + "() returned observation[" +
                                 std::to_string(i) + "] = " + std::to_string(observation[i]) + "; observations must be finite");
    if (!std::isfinite(reward))
      throw std::runtime_error("plugin task " + env_->spec().name + ": its step() returned the reward " + std::to_string(reward) +
                               "; rewards must be finite");
  }

  Env* env_;
  DestroyFunction destroy_;
};

}  // namespace

bool is_plugin_task(const std::string& task) { return task.rfind(kPluginTaskPrefix, 0) == 0; }

std::unique_ptr<Env> make_plugin_env(const std::filesystem::path& library) {
  const Plugin& p = load(library);
  Env* env = p.create("{}");
  if (!env) refuse(library, "quadcrl_create_env returned no environment");
  auto wrapped = std::make_unique<PluginEnv>(env, p.destroy);
  const EnvSpec& s = wrapped->spec();
  if (s.observation_size < 1 || s.action_size < 1 || static_cast<int>(s.action_low.size()) != s.action_size ||
      static_cast<int>(s.action_high.size()) != s.action_size || !(s.control_period_s > 0) || s.max_episode_steps < 1)
    refuse(library, "its EnvSpec is incomplete (sizes, action bounds, control period and episode limit are required)");
  return wrapped;
}

}  // namespace quadcrl::sim
