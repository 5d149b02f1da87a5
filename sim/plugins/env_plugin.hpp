// Custom environments as plugins: a user implements sim::Env (sim/env.hpp) in a shared
// library of their own and trains on it with `--task plugin:/path/libmyenv.so`.
//
// The library exports three C functions (declare them with the macros below):
//   int quadcrl_env_plugin_abi(void);                  — return QUADCRL_ENV_PLUGIN_ABI
//   quadcrl::sim::Env* quadcrl_create_env(const char* options);
//                                                      — a new environment (nullptr: refused);
//                                                        `options` is a JSON object, "{}" today
//   void quadcrl_destroy_env(quadcrl::sim::Env* env);  — deletes what create returned
// Every process (each rollout worker) loads the library and creates its own environments,
// so an environment needs no locking. Env is a C++ class: build the plugin with the same
// compiler and standard library as quadcrl, against this header; QUADCRL_ENV_PLUGIN_ABI
// changes whenever Env, EnvSpec, StepInfo or StepResult change, and a plugin built for
// another version is refused. examples/plugin/ is a complete one.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "sim/env.hpp"

#define QUADCRL_ENV_PLUGIN_ABI 1

#define QUADCRL_ENV_PLUGIN_EXPORT extern "C" __attribute__((visibility("default")))

namespace quadcrl::sim {

inline constexpr const char* kPluginTaskPrefix = "plugin:";
bool is_plugin_task(const std::string& task);

// Loads the library (once per process) and creates one environment from it. Throws
// std::runtime_error naming the library and the problem: it cannot be loaded, lacks one of
// the three functions, was built for another ABI version, or refused to create one.
std::unique_ptr<Env> make_plugin_env(const std::filesystem::path& library);

}  // namespace quadcrl::sim
