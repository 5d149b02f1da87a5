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
// compiler and standard library as quadcrl, against this header. A plugin needs none of
// quadcrl's libraries (what sim/env.hpp offers it is inline). examples/plugin/ is a
// complete one.
//
// The handshake value QUADCRL_ENV_PLUGIN_ABI carries two things, both taken from the
// plugin's own compilation: the interface version (which changes whenever Env, EnvSpec,
// StepInfo, StepResult or these functions change) and the std::string the plugin was built
// with (EnvSpec holds one, so libstdc++'s old and new string ABIs, or libc++, cannot mix).
// A plugin that differs in either is refused, naming which.
#pragma once

#include <filesystem>
#include <memory>
#include <string>

#include "sim/env.hpp"

#define QUADCRL_ENV_PLUGIN_VERSION 2

// Which std::string: 1 libstdc++'s new (C++11) ABI, 2 its old one, 3 libc++, 4 other.
#if defined(_GLIBCXX_USE_CXX11_ABI)
#define QUADCRL_ENV_PLUGIN_STRING_ABI (_GLIBCXX_USE_CXX11_ABI ? 1 : 2)
#elif defined(_LIBCPP_VERSION)
#define QUADCRL_ENV_PLUGIN_STRING_ABI 3
#else
#define QUADCRL_ENV_PLUGIN_STRING_ABI 4
#endif

// The version in the low 16 bits, the string ABI above them.
#define QUADCRL_ENV_PLUGIN_ABI (QUADCRL_ENV_PLUGIN_VERSION | QUADCRL_ENV_PLUGIN_STRING_ABI << 16)

#define QUADCRL_ENV_PLUGIN_EXPORT extern "C" __attribute__((visibility("default")))

namespace quadcrl::sim {

inline constexpr const char* kPluginTaskPrefix = "plugin:";
bool is_plugin_task(const std::string& task);

// Loads the library (once per process) and creates one environment from it. Throws
// std::runtime_error naming the library and the problem: it cannot be loaded, lacks one of
// the three functions, was built for another interface version or with another
// std::string, or refused to create one.
std::unique_ptr<Env> make_plugin_env(const std::filesystem::path& library);

}  // namespace quadcrl::sim
